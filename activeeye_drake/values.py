"""Values that travel through Drake ports and state.

pydrake holds a Python object in an ``AbstractValue`` and clones it with
``copy.deepcopy`` whenever Drake copies a state (every unrestricted update of
the system that owns it) or an output. A frozen dataclass whose arrays are
never written after construction can be shared instead of copied: the
``SharedOnCopy`` mixin makes both copies return the object itself.
"""

from __future__ import annotations

import numpy as np


class SharedOnCopy:
    """Mixin for immutable values: ``copy`` and ``deepcopy`` return ``self``."""

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self


def frozen_array(array: np.ndarray) -> np.ndarray:
    """``array`` marked read-only, so a shared value cannot be changed in place."""
    array = np.asarray(array)
    array.flags.writeable = False
    return array


class CopiesContainers:
    """Mixin for the mutable state dataclasses a servo advances in place.

    Drake copies a system's abstract state before each of its updates. These
    states replace their arrays and never write into one, and change only
    lists, dicts, the dicts held in lists, and nested states of this kind; so
    a copy needs new containers (and copies of the nested states), not new
    arrays."""

    def __deepcopy__(self, memo):
        cls = type(self)
        new = cls.__new__(cls)
        fields = new.__dict__
        fields.update(self.__dict__)
        for name, value in self.__dict__.items():
            if type(value) is list:
                fields[name] = [dict(x) if type(x) is dict else x for x in value]
            elif type(value) is dict:
                fields[name] = dict(value)
            elif isinstance(value, CopiesContainers):
                fields[name] = value.__deepcopy__(memo)
        return new

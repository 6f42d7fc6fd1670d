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

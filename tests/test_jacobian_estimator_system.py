"""The Jacobian estimator block: what it learns from its input port, when,
and what its output ports say."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from activeeye_drake.servo.estimators import Kalman, ReprobeOnly
from activeeye_drake.servo.estimators import make_estimator
from activeeye_drake.servo.protocol import (LearnFromProbes, LearnFromStep, LearningRequest,
                                            RescaleForZoom)
from activeeye_drake.systems.jacobian_estimator import JacobianEstimatorSystem

TICK_S = 0.02
# A J of the paper's size at 25 mm (px per m), well conditioned.
J_TRUE = np.array([[-40.0, 2300.0, 30.0], [60.0, -20.0, 2250.0], [900.0, 15.0, -40.0]])
PROBES_M = 0.01 * np.eye(3)


def _block(config=ReprobeOnly()):
    system = JacobianEstimatorSystem(make_estimator(config), TICK_S)
    context = system.CreateDefaultContext()
    port = system.GetInputPort("learning")
    port.FixValue(context, AbstractValue.Make(LearningRequest()))
    return system, context, port, Simulator(system, context)


def _J(system, context) -> np.ndarray:
    return system.GetOutputPort("J").Eval(context).reshape(3, 3)


def test_probes_are_learned_half_a_tick_after_they_are_sent():
    system, context, port, simulator = _block()
    simulator.AdvanceTo(TICK_S)
    assert np.all(np.isnan(_J(system, context)))
    # Noise-free probes: u = J (T - F), so each probe dF changes u by -J dF.
    port.FixValue(context, AbstractValue.Make(
        LearningRequest(1, LearnFromProbes(-J_TRUE @ PROBES_M, PROBES_M))))
    simulator.AdvanceTo(1.4 * TICK_S)
    assert np.all(np.isnan(_J(system, context))), "learned before its update time"
    simulator.AdvanceTo(1.6 * TICK_S)
    np.testing.assert_allclose(_J(system, context), J_TRUE, rtol=1e-12)
    assert system.model(context).learned == 1
    assert system.model(context).time_s == pytest.approx(1.5 * TICK_S)
    assert system.GetOutputPort("condition_number").Eval(context)[0] == pytest.approx(
        np.linalg.cond(J_TRUE))


def test_a_request_is_learned_once_and_a_zoom_scales_J_by_k():
    system, context, port, simulator = _block()
    port.FixValue(context, AbstractValue.Make(
        LearningRequest(1, LearnFromProbes(-J_TRUE @ PROBES_M, PROBES_M))))
    simulator.AdvanceTo(0.1)
    port.FixValue(context, AbstractValue.Make(LearningRequest(2, RescaleForZoom(1.4))))
    simulator.AdvanceTo(0.2)
    # Eq. (5): every row scales by k = f'/f, once however long the request stays.
    np.testing.assert_allclose(_J(system, context), 1.4 * J_TRUE, rtol=1e-12)
    assert system.model(context).learned == 2


def test_a_step_refines_J_and_the_covariance_port_carries_the_kalman_P():
    system, context, port, simulator = _block(Kalman())
    J0 = J_TRUE + np.diag([200.0, -150.0, 100.0])
    port.FixValue(context, AbstractValue.Make(
        LearningRequest(1, LearnFromProbes(-J0 @ PROBES_M, PROBES_M))))
    simulator.AdvanceTo(TICK_S)
    P = system.GetOutputPort("covariance").Eval(context)
    # vec(J)'s covariance: 9 x 9, symmetric and positive definite.
    assert P.shape == (9, 9) and np.all(np.isfinite(P))
    np.testing.assert_allclose(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    dF = np.array([0.004, -0.003, 0.002])
    before = np.linalg.norm(_J(system, context) @ dF - J_TRUE @ dF)
    port.FixValue(context, AbstractValue.Make(
        LearningRequest(2, LearnFromStep(dF, -J_TRUE @ dF))))
    simulator.AdvanceTo(2 * TICK_S)
    after = np.linalg.norm(_J(system, context) @ dF - J_TRUE @ dF)
    assert after < before, "the step's own prediction error did not shrink"


def test_an_estimator_without_a_covariance_leaves_that_port_empty():
    system, context, port, simulator = _block()
    port.FixValue(context, AbstractValue.Make(
        LearningRequest(1, LearnFromProbes(-J_TRUE @ PROBES_M, PROBES_M))))
    simulator.AdvanceTo(TICK_S)
    assert system.GetOutputPort("covariance").Eval(context).size == 0


def test_a_step_before_any_probe_is_an_error():
    system, context, port, simulator = _block()
    port.FixValue(context, AbstractValue.Make(LearningRequest(1, RescaleForZoom(1.4))))
    with pytest.raises(ValueError, match="before any estimate"):
        simulator.AdvanceTo(TICK_S)

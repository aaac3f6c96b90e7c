"""The identified state-space plant under LQG in run_study: exact discrete stepping, integral action,
the model.toml round trip from run_identify, the LQG paper's flow study, and the StudyErrors.

References: a hand-written loop of x+ = A x + B u with LQGController.step (the simulator must reproduce it to
rounding); integral action gives zero steady-state error for a step (LQG paper eqs 9-12); the paper's study
(studies/lqg_flow.toml, eq 3 with a66 = 1.899) and the gain the earlier design found, k_i = 242.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from rig import thesis

from vdesign.assemble import lqg_design_from_study, lqg_loop_report, run_study
from vdesign.control.lqg import LQGController
from vdesign.study import StudyError, load_study, parse_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"
A = [[1.6, -0.68], [1.0, 0.0]]  # poles 0.8 +- 0.2j, DC gain C (I - A)^-1 B = 1.25
B = [[1.0], [0.0]]
C = [[0.1, 0.1]]
K = [[0.5], [0.2]]


def lqg_study(**controller: object) -> dict:
    return {
        "plant": {"type": "statespace", "A": A, "B": B, "C": C, "K": K, "sample_time": "10 ms"},
        "controller": {"type": "lqg", "w_i": 100.0, "w_q": 1.0, "r": 0.01, "u_min": -4.0, "u_max": 4.0} | controller,
        "trajectory": {"type": "step", "amplitude": 2.0, "start": "0.1 s", "duration": "3 s"},
        "simulation": {"control_rate": "100 Hz"},
    }


def test_step_has_zero_steady_state_error_and_matches_a_hand_loop() -> None:
    study = parse_study(lqg_study(), name="ss")
    res = run_study(study)
    assert res.ok
    y = res.position
    assert y[-1] == pytest.approx(2.0, abs=1e-6)  # integral action: no steady-state error
    assert np.max(np.abs(res.offset_command)) <= 4.0 + 1e-12
    # the same loop by hand: discrete plant stepped once per sample, LQGController.step on the measurement
    ctl = LQGController(lqg_design_from_study(study), u_min=-4.0, u_max=4.0)
    x = np.zeros(2)
    a, b, c = np.array(A), np.array(B)[:, 0], np.array(C)
    hand = []
    for t in res.time:
        yk = c @ x
        hand.append(yk[0])
        u = ctl.step(yk, 2.0 if t >= 0.1 - 1e-12 else 0.0)[0]
        x = a @ x + b * u
    assert np.max(np.abs(np.array(hand) - y)) < 1e-12


def test_control_rate_must_equal_the_sample_time() -> None:
    data = lqg_study()
    data["simulation"]["control_rate"] = "1 kHz"
    with pytest.raises(
        StudyError, match="simulation.control_rate: 1000 Hz must equal 1 / the model's sample time"
    ) as info:
        run_study(parse_study(data, name="ss"))
    assert "\n" not in str(info.value)


def test_study_errors() -> None:
    with pytest.raises(StudyError, match="tracked"):
        run_study(parse_study(lqg_study(tracked=1), name="ss"))
    with pytest.raises(StudyError, match="u_min"):
        run_study(parse_study(lqg_study(u_min=5.0), name="ss"))
    bad = lqg_study()
    bad["plant"]["B"] = [[1.0]]
    with pytest.raises(StudyError, match="plant: B has shape"):
        run_study(parse_study(bad, name="ss"))
    pump = thesis({"controller": {"type": "lqg", "w_i": 1.0, "r": 1.0}})
    with pytest.raises(StudyError, match="statespace plant"):
        run_study(parse_study(pump, name="pc"))


def test_model_toml_round_trip(tmp_path: Path) -> None:
    from test_identify_run import write_subspace_log

    from vdesign.sysid import run_identify

    res = run_identify(write_subspace_log(tmp_path / "pump.csv", n=2000), "subspace")
    (tmp_path / "model.toml").write_text(res.model_toml())
    sub = res.subspace
    assert sub is not None
    y0, u0 = float(sub.y_offset[0]), float(sub.u_offset[0])
    study_text = f"""
name = "roundtrip"
[plant]
type = "statespace"
model = "model.toml"
[controller]
type = "lqg"
w_i = 1000.0
w_q = 1.0
w_p = 0.0
r = 0.01
u_min = {u0 - 10.0}
u_max = {u0 + 10.0}
[trajectory]
type = "step"
offset = {y0}
amplitude = 0.3
start = "0.2 s"
duration = "4 s"
[simulation]
control_rate = "100 Hz"
"""
    (tmp_path / "study.toml").write_text(study_text)
    out = run_study(load_study(tmp_path / "study.toml"))  # model path relative to the study file
    assert out.ok
    assert out.position[0] == pytest.approx(y0)  # starts at the model's operating point
    # the flow's DC gain is about 0.08 per input unit: 0.3 above the operating point needs ~3.7 of the +-10
    assert out.position[-1] == pytest.approx(y0 + 0.3, abs=1e-4)
    assert "y1" in out.outputs


def test_paper_flow_study_runs() -> None:
    study = load_study(STUDIES / "lqg_flow.toml")
    design = lqg_design_from_study(study)
    assert float(design.lqr.integral_gain[0, 0]) == pytest.approx(242.0, abs=0.5)  # not the published 637.7
    res = run_study(study)
    assert res.ok and res.time.size == 350
    assert res.position[0] == pytest.approx(14.0)
    assert res.position[-1] == pytest.approx(17.0, abs=0.05)  # 14 -> 17 L/min
    assert np.all((res.offset_command >= 0.0) & (res.offset_command <= 10.0))  # the valve's 0..10 V
    notes = tomllib.loads((STUDIES / "lqg_flow.toml").read_text())["notes"]
    assert "242" in notes and "637.7" in notes


def test_loop_report(tmp_path: Path) -> None:
    frame, plot = lqg_loop_report(load_study(STUDIES / "lqg_flow.toml"))
    assert "frequency_Hz" in frame.columns and len(frame) > 100
    plot(tmp_path / "bode.png")
    assert (tmp_path / "bode.png").stat().st_size > 1000

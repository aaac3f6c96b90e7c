"""run_identify, the library entry of `vdesign identify`: pem on the thesis rig's study, subspace on a known
system, and the one-line DataError of every bad-data case.

Subspace reference: a known 2nd-order discrete innovations model (pole pair at 0.9 e^{+-j 0.3}, one input,
two outputs, innovations std 0.1) driven by seeded white noise; the identified model must have order 2
and match the true frequency response within 3 % (independent reference: the true matrices'
C (zI - A)^-1 B evaluated by vdesign.control.loop.frequency_response).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vdesign.control.loop import frequency_response
from vdesign.study import StudyError
from vdesign.sysid import DataError, IdentifyResult, run_identify

DT = 0.01
STUDIES = Path(__file__).resolve().parents[1] / "studies"


def true_system() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rho, th = 0.9, 0.3
    A = np.array([[rho * np.cos(th), -rho * np.sin(th)], [rho * np.sin(th), rho * np.cos(th)]])
    B = np.array([[1.0], [0.5]])
    C = np.array([[1.0, 0.0], [0.3, 1.0]])
    return A, B, C


def write_subspace_log(path: Path, n: int = 3000, seed: int = 3) -> Path:
    A, B, C = true_system()
    K = np.array([[0.3, 0.0], [0.1, 0.2]])  # innovations gain: the LQG paper's model class (eqs 1-2)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = 0.1 * rng.standard_normal((n, 2))
    x, y = np.zeros(2), np.empty((n, 2))
    for k in range(n):
        y[k] = C @ x + e[k]
        x = A @ x + B[:, 0] * u[k] + K @ e[k]
    frame = pd.DataFrame({"time_s": np.arange(n) * DT, "valve_V": u + 5.0, "flow_L_min": y[:, 0] + 14.0})
    frame["pressure_bar"] = y[:, 1] + 80.0
    frame.to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def subspace_run(tmp_path_factory: pytest.TempPathFactory) -> IdentifyResult:
    path = write_subspace_log(tmp_path_factory.mktemp("sub") / "pump.csv")
    return run_identify(path, "subspace")  # defaults: first column after time is the input


def test_subspace_recovers_order_and_frequency_response(subspace_run: IdentifyResult) -> None:
    res = subspace_run.subspace
    assert res is not None and res.order == 2
    assert res.input_names == ("valve_V",) and res.output_names == ("flow_L_min", "pressure_bar")
    assert res.u_offset[0] == pytest.approx(5.0, abs=0.1)
    A, B, C = true_system()
    f = np.linspace(0.05, 20.0, 40)  # up to 0.4 of the Nyquist frequency
    g_true = frequency_response(A, B, C, np.zeros((2, 1)), DT, f)
    g_id = res.frequency_response(f)
    assert np.max(np.abs(g_id - g_true) / np.abs(g_true)) < 0.03
    assert np.all(subspace_run.fit_pct > 90.0)


def test_subspace_reports(subspace_run: IdentifyResult, tmp_path: Path) -> None:
    model = tomllib.loads(subspace_run.model_toml())
    assert model["order"] == 2 and model["sample_time"] == pytest.approx(DT)
    assert np.array(model["A"]).shape == (2, 2) and model["outputs"] == ["flow_L_min", "pressure_bar"]
    frame = subspace_run.fit_frame()
    for col in ("order", "singular_value", "fit_sim_flow_L_min_pct", "chosen", "white_flow_L_min"):
        assert col in frame.columns
    chosen = frame[frame.chosen]
    assert len(chosen) == 1 and bool(chosen.white_flow_L_min.iloc[0])  # innovations of the right model are white
    head = subspace_run.headline()
    assert head["order"] == 2 and head["method"] == "subspace" and head["fit_flow_L_min_pct"] > 90.0
    subspace_run.plot(tmp_path / "fit.png")
    assert (tmp_path / "fit.png").stat().st_size > 1000


def test_subspace_columns_by_name(tmp_path: Path) -> None:
    path = write_subspace_log(tmp_path / "pump.csv", n=1500)
    res = run_identify(path, "subspace", order=2, outputs=["flow_L_min"])  # inputs: the rest
    assert res.subspace is not None and res.subspace.input_names == ("valve_V", "pressure_bar")
    assert res.subspace.order == 2


def test_pem_with_the_prototype_study(tmp_path: Path) -> None:
    from test_pem import TRUTH, make_pem_log

    path, _ = make_pem_log(tmp_path)
    res = run_identify(path, "pem", study=STUDIES / "identify_prototype.toml")
    assert res.pem is not None
    for name, true in TRUTH.items():
        assert res.pem.value(name) == pytest.approx(true, rel=0.03), name
    head = res.headline()
    assert head["bulk_modulus_kPa"] == pytest.approx(700.0, rel=0.03) and head["fit_position_mm_pct"] > 90.0
    frame = res.fit_frame()
    assert list(frame.segment[:2]) == ["estimation", "validation"] and "parameter" in frame.columns
    assert "effective_bulk_modulus" in tomllib.loads(res.model_toml())["fluid"]
    res.plot(tmp_path / "pem.png")
    assert res.measured.shape == res.simulated.shape


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_bad_data_one_line(tmp_path: Path) -> None:
    good = write_subspace_log(tmp_path / "good.csv", n=1000)
    frame = pd.read_csv(good)
    nan = frame.copy()
    nan.loc[17, "flow_L_min"] = np.nan
    nan.to_csv(tmp_path / "nan.csv", index=False)
    inf = frame.copy()
    inf.loc[5, "flow_L_min"] = np.inf
    inf.to_csv(tmp_path / "inf.csv", index=False)
    const = frame.copy()
    const["valve_V"] = 5.0
    const.to_csv(tmp_path / "const.csv", index=False)
    frame.iloc[:40].to_csv(tmp_path / "short.csv", index=False)
    ragged = _write(tmp_path / "ragged.csv", "time_s,u_V,y_L_min\n0,1,2\n0.01,2,3,4\n0.02,1,2\n")
    cases = [
        (tmp_path / "nan.csv", {}, "nan.csv: column 'flow_L_min' is NaN, infinite or empty at row 17"),
        (tmp_path / "inf.csv", {}, "inf.csv: column 'flow_L_min' is NaN, infinite or empty at row 5 .file line 7"),
        (tmp_path / "const.csv", {}, "constant"),
        (tmp_path / "short.csv", {}, "too few"),
        (ragged, {}, "ragged.csv: line 3 has 4 fields, the header has 3"),
        (good, {"inputs": ["valve_mV"]}, "not in the log"),
        (tmp_path / "missing.csv", {}, "missing.csv: no such log"),
        (_write(tmp_path / "one.csv", "time_s,u\n0,1\n0.01,2\n"), {}, "need an input and an output"),
    ]
    for path, kwargs, text in cases:
        with pytest.raises(DataError, match=text) as info:
            run_identify(path, "subspace", **kwargs)
        assert "\n" not in str(info.value)
    with pytest.raises(DataError, match="mm or m"):
        run_identify(good, "pem", study=STUDIES / "identify_prototype.toml", inputs=["valve_V"], outputs=["flow_L_min"])
    with pytest.raises(StudyError, match="needs a study"):
        run_identify(good, "pem")
    with pytest.raises(ValueError, match="unknown identification method"):
        run_identify(good, "arx")
    with pytest.raises(ValueError, match="order"):
        run_identify(good, "subspace", order="two")

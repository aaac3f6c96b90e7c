"""Loop analysis: frequency responses against closed forms, loop identities, margins against a dense-grid
computation in the test, and the LQG paper's Figure 14 statements (disturbance attenuation at low frequency)."""

import numpy as np
import pytest

from vdesign.control.loop import analyse_loop, controller_statespace, frequency_response, plot_loop
from vdesign.control.lqg import design_lqg

DT = 0.01


@pytest.fixture(scope="module")
def first_order():
    # y = 0.1 / (z - 0.9) u; innovations gain 0.5
    return design_lqg([[0.9]], [[0.1]], [[1.0]], DT, K=[[0.5]], w_integral=100.0, output_weights=[1.0], r=0.01)


def test_frequency_response_closed_form():
    f = np.array([0.0, 1.0, 10.0, 40.0])
    z = np.exp(2j * np.pi * f * DT)
    g = frequency_response([[0.9]], [[0.1]], [[1.0]], [[0.2]], DT, f)
    np.testing.assert_allclose(g[:, 0, 0], 0.1 / (z - 0.9) + 0.2, rtol=1e-12)


def test_loop_identities(first_order):
    res = analyse_loop(first_order)
    np.testing.assert_allclose(res.S + res.T, np.ones_like(res.S), atol=1e-12)  # S + T = I
    assert res.stable
    # integral action: |S| -> 0 and Tr -> 1 as f -> 0 (at the lowest grid point, 0.05 Hz)
    assert abs(res.S[0, 0, 0]) < 0.05
    assert abs(res.Tr[0, 0, 0]) == pytest.approx(1.0, abs=1e-3)
    # closed-loop poles of plant + controller = regulator poles and observer poles (separation principle)
    np.testing.assert_allclose(
        np.sort_complex(res.closed_loop_poles), np.sort_complex(first_order.closed_loop_poles), atol=1e-8
    )


def test_margins_against_dense_grid(first_order):
    res = analyse_loop(first_order)
    Ac, Bcy, _, Cc, _ = controller_statespace(first_order)
    f = np.linspace(1e-3, 49.99, 20001)
    loop = (
        -frequency_response(Ac, Bcy, Cc, [[0.0]], DT, f) * frequency_response([[0.9]], [[0.1]], [[1.0]], [[0.0]], DT, f)
    )[:, 0, 0]
    k = np.flatnonzero(np.diff(np.sign(np.abs(loop) - 1.0)))[0]  # gain crossover
    pm = 180.0 + np.degrees(np.angle(loop[k]))
    assert res.gain_crossover_Hz == pytest.approx(f[k], abs=2 * (f[1] - f[0]))
    assert res.phase_margin_deg == pytest.approx(pm, abs=0.2)
    phase = np.unwrap(np.angle(loop))
    cross = np.flatnonzero(np.diff(np.sign(phase + np.pi)))
    if cross.size:
        gm = -20.0 * np.log10(np.abs(loop[cross[0]]))
        assert res.gain_margin_dB == pytest.approx(gm, abs=0.1)
    else:
        assert res.gain_margin_dB == np.inf


def test_frame_and_plot(first_order, tmp_path):
    res = analyse_loop(first_order, output_names=("q",), input_names=("u",))
    frame = res.to_frame()
    for col in ("frequency_Hz", "S_q_q_dB", "S_q_q_deg", "T_q_q_dB", "CS_u_q_dB", "Tr_q_q_dB", "L_u_u_deg"):
        assert col in frame.columns
    assert len(frame) == 400
    mag = frame["Tr_q_q_dB"].to_numpy()
    k = np.searchsorted(frame["frequency_Hz"].to_numpy(), res.bandwidth_Hz)
    assert mag[k] < mag[0] - 3.0 <= mag[k - 1]  # bandwidth: first -3 dB point
    path = tmp_path / "loop.png"
    plot_loop(res, path)
    assert path.stat().st_size > 10_000


def test_paper_model_sensitivities():
    """LQG paper Figure 14: S of the flow attenuates output disturbances ~100x (-40 dB) at low frequency."""
    from test_lqg import PAPER_B, PAPER_C, PAPER_K, PAPER_WEIGHTS, _paper_a  # the LQG paper's published model (eq 3)

    d = design_lqg(_paper_a(), PAPER_B, PAPER_C, DT, K=PAPER_K, **PAPER_WEIGHTS)
    res = analyse_loop(d, output_names=("q", "p"))
    assert res.stable
    assert 20.0 * np.log10(abs(res.S[0, 0, 0])) < -35.0
    assert 0.5 < res.bandwidth_Hz < 20.0
    assert res.phase_margin_deg > 30.0 and res.gain_margin_dB > 3.0

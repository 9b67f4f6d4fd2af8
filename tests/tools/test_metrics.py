"""ISO 2631-1 Wk against its check values; the indices against hand-computed ones."""
import numpy as np
import pytest
from scipy import signal

from emulator.plant import layout as L
from tools.bench import metrics

CHECK = {1.0: 0.482, 6.3: 1.054, 31.5: 0.405}    # docs/results.md / ISO 2631-1 Table 3


@pytest.mark.parametrize("f,gain", CHECK.items())
def test_wk_check_values(f, gain):
    num, den = metrics.wk_analog()
    _, h = signal.freqs(num, den, worN=[2 * np.pi * f])
    assert abs(h[0]) == pytest.approx(gain, abs=0.002)
    _, hd = signal.sosfreqz(metrics.wk_digital(1000.0), worN=[f], fs=1000.0)
    assert abs(hd[0]) == pytest.approx(gain, rel=0.01)


def test_weighted_rms_of_a_sine_is_its_weight_times_its_rms():
    fs = 1000.0
    t = np.arange(int(20 * fs)) / fs
    a = 2.0 * np.sin(2 * np.pi * 6.3 * t)
    aw = metrics.wk_filter(a, fs)[int(5 * fs):]
    assert np.sqrt(np.mean(aw ** 2)) == pytest.approx(1.054 * 2 / np.sqrt(2), rel=0.01)


def test_indices_of_a_made_up_run():
    fs, n = 1000.0, 3000
    obs = np.zeros((n, L.NOUTPUT))
    states = np.zeros((n, L.NSTATE))
    obs[:, L.O_TYRE_F] = 400.0
    obs[:, L.O_TYRE_R] = 500.0
    obs[1000:1100, L.O_TYRE_R] = 0.0                     # 0.1 s in the air
    obs[2000:2050, L.O_TRAVEL_R] = 0.105                 # one bottom-out, 50 ms
    obs[:, L.O_TRAVEL_F] = 0.02
    states[-1, L.E_MR] = 12.5
    states[-1, L.E_COIL] = 3.0
    m = metrics.indices(obs, states, fs, 0.100, 0.110, 0.010, pedalling=True)
    assert m["contact_loss_s"] == pytest.approx(0.1)
    assert m["bottom_outs"] == 1 and m["bottom_out_s"] == pytest.approx(0.05)
    assert m["rear_travel_max_m"] == pytest.approx(0.105) and m["front_travel_rms_m"] == pytest.approx(0.02)
    assert m["bob_energy_j"] == 12.5 and m["coil_energy_j"] == 3.0
    assert m["tyre_load_rms_n"] == pytest.approx(np.sqrt(np.std(obs[:, L.O_TYRE_R]) ** 2 / 2))
    assert set(m) == set(metrics.KEYS)


def test_the_saddle_indices_of_a_sine_have_their_known_values():
    """A 2 m/s² sine at 6.3 Hz for 60 s, faded in over 2 s (so that the filter starts
    without a transient): Wk RMS = 1.054 · 2/√2 · √mean(e²) for its envelope e; VDV =
    1.054 · 2 · (3/8 · ∫e⁴ dt)^¼ (the mean of sin⁴ is 3/8); peak = 2 (unweighted); crest
    factor = 1.054 · 2 / RMS."""
    fs, seconds, amp, gain = 1000.0, 60.0, 2.0, CHECK[6.3]
    t = np.arange(int(seconds * fs)) / fs
    envelope = np.minimum(1.0, t / 2.0)
    m = metrics.saddle(amp * envelope * np.sin(2 * np.pi * 6.3 * t), fs)
    rms = gain * amp / np.sqrt(2) * np.sqrt(np.mean(envelope ** 2))
    assert m["wk_rms_saddle_ms2"] == pytest.approx(rms, rel=0.01)
    assert m["vdv_saddle"] == pytest.approx(gain * amp * (3 / 8 * np.sum(envelope ** 4) / fs) ** 0.25,
                                            rel=0.01)
    assert m["peak_saddle_ms2"] == pytest.approx(amp, rel=1e-4)
    assert m["crest_factor"] == pytest.approx(gain * amp / rms, rel=0.01)

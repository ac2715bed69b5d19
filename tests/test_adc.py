"""ADC: micrometres -> codes (rounding, clipping counted) -> the firmware's micrometre words."""

import numpy as np
import pytest

from dsp.formats import make_arith
from firmware_model.adc import AdcConfig, adc_codes, scale_codes
from host.sim import simulate


def test_lsb_and_scale_from_bits_range_and_sensitivity():
    cfg = AdcConfig(bits=12, full_scale_v=10.0, sensitivity_v_per_mm=7.87)
    assert cfg.lsb_v == 20.0 / 4096
    assert cfg.um_per_code == pytest.approx(20.0 / 4096 / 7.87e-3)
    assert cfg.code_range == (-2048, 2047)


def test_codes_round_to_nearest_and_scale_back_within_half_an_lsb():
    cfg = AdcConfig()
    y = np.linspace(-500.0, 500.0, 1001)
    r = adc_codes(y, cfg)
    back = r.codes * cfg.um_per_code
    assert np.max(np.abs(back - y)) <= 0.5 * cfg.um_per_code + 1e-9
    assert int(r.clipped) == 0


def test_clipping_is_counted_per_stream():
    cfg = AdcConfig(bits=8, full_scale_v=1.0)               # +-1 V = +-127 um at 7.87 V/mm
    y = np.array([[0.0, 500.0], [200.0, -500.0], [10.0, 0.0]])
    r = adc_codes(y, cfg)
    assert r.clipped.tolist() == [1, 2]
    assert r.codes.min() == -128 and r.codes.max() == 127


def test_gap_offset_mismatch_reads_as_a_dc_bias():
    cfg = AdcConfig(bits=16, gap_v=-9.0, offset_v=-8.9)       # card removes 0.1 V too little
    r = adc_codes(np.zeros(4), cfg)
    bias = r.codes * cfg.um_per_code
    assert bias == pytest.approx(np.full(4, -0.1 / 7.87e-3), abs=cfg.um_per_code)


def test_simulated_recording_round_trips_exactly_through_the_codes():
    # the simulator quantizes with the same 12-bit, +-10 V, 7.87 V/mm chain (host.sim.sensors)
    rec = simulate("rotor-kit", "imbalance", seconds=0.2, seed=1)
    cfg = AdcConfig()
    r = adc_codes(rec.y1, cfg)
    assert np.allclose(r.codes * cfg.um_per_code, rec.y1, rtol=0, atol=1e-9)


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
def test_firmware_scaling_counts_float_mpyf_and_stores(fmt):
    ar, cfg = make_arith(fmt), AdcConfig()
    codes = np.array([-2048, -1, 0, 5, 2047])
    words = scale_codes(codes, cfg, ar=ar)
    assert dict(ar.counts) == {"FLOAT": 1, "LDF": 1, "MPYF": 1, "STF": 1}
    got = np.asarray(ar.decode(words), dtype=np.float64)
    assert np.allclose(got, codes * cfg.um_per_code, rtol=2 ** -22, atol=0)


@pytest.mark.parametrize("kw", [{"bits": 1}, {"full_scale_v": 0.0},
                                {"sensitivity_v_per_mm": 0.0}])
def test_bad_configuration_is_refused(kw):
    with pytest.raises(ValueError):
        AdcConfig(**kw)


def test_non_finite_signal_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        adc_codes(np.array([0.0, np.nan]), AdcConfig())

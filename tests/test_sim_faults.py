"""Fault signatures on the spectra of the sampled (200 Hz) probe signals."""

import numpy as np
import pytest

from host.sim import rigs, simulate

SEEDS = (0, 1, 2)


def spectrum(rec):
    """Single-sided amplitude spectrum (um) of y1, y2, Hann window, mean removed."""
    y = np.c_[rec.y1, rec.y2]
    y = (y - y.mean(0)) * np.hanning(rec.n)[:, None]
    amp = np.abs(np.fft.rfft(y, axis=0)) * 4.0 / rec.n
    return np.fft.rfftfreq(rec.n, 1.0 / rec.fs), amp


def line(rec, f0):
    """Peak amplitude within +-0.3 Hz of f0, per channel."""
    f, amp = spectrum(rec)
    return amp[np.abs(f - f0) <= 0.3].max(0)


def nonsync_rms(rec, f_rot):
    """RMS of the spectrum 5-95 Hz away from 1X, 2X, 3X: broadband energy."""
    f, amp = spectrum(rec)
    keep = (f > 5) & (f < 95)
    for k in (1, 2, 3):
        keep &= np.abs(f - k * f_rot) > 1.0
    return np.sqrt((amp[keep] ** 2).sum(0) / 1.5)


def runs(rig, condition):
    return [simulate(rig, condition, seconds=8.0, seed=s) for s in SEEDS]


@pytest.fixture(scope="module", params=["rotor-kit", "fan"])
def rig_runs(request):
    rig = rigs.get_rig(request.param)
    return rig, {c: runs(rig.name, c) for c in rig.conditions}


def test_imbalance_raises_1x(rig_runs):
    rig, rec = rig_runs
    f1 = rig.motor.speed_rpm / 60
    for normal, fault in zip(rec["normal"], rec["imbalance"]):
        assert np.all(line(fault, f1) > 2.0 * line(normal, f1))


def test_misalignment_raises_2x_and_shifts_centerline(rig_runs):
    rig, rec = rig_runs
    f1 = rig.motor.speed_rpm / 60
    for normal, fault in zip(rec["normal"], rec["misalignment"]):
        assert np.all(line(fault, 2 * f1) > 5.0 * line(normal, 2 * f1))
        assert np.all(line(fault, 2 * f1) > 0.3 * line(fault, f1))
        assert abs(fault.y2.mean() - normal.y2.mean()) > 5.0


def test_looseness_brings_half_and_one_and_half_harmonics(rig_runs):
    rig, rec = rig_runs
    f1 = rig.motor.speed_rpm / 60
    half = [line(r, 0.5 * f1)[1] for r in rec["looseness"]]
    normal = [line(r, 0.5 * f1)[1] for r in rec["normal"]]
    assert np.median(half) > 20 * max(normal)
    for fault, base in zip(rec["looseness"], rec["normal"]):
        assert line(fault, 1.5 * f1)[1] > 3 * line(base, 1.5 * f1)[1]


def test_disturbance_shows_the_friction_wheel_frequency():
    rig = rigs.get_rig("rotor-kit")
    f_d = rig.faults.dist_speed_ratio * rig.motor.speed_rpm / 60
    for normal, fault in zip(runs(rig.name, "normal"), runs(rig.name, "disturbance")):
        assert line(fault, f_d)[1] > 10 * line(normal, f_d)[1]
        assert line(fault, f_d)[0] > 3 * line(normal, f_d)[0]


def test_faulty_bearing_raises_broadband_energy_and_bpfo(rig_runs):
    rig, rec = rig_runs
    f1 = rig.motor.speed_rpm / 60
    for normal, fault in zip(rec["normal"], rec["faulty-bearing"]):
        assert nonsync_rms(fault, f1)[1] > 1.4 * nonsync_rms(normal, f1)[1]
    bpfo = rig.bpfo_ratio() * f1
    if bpfo < 0.4 * rec["normal"][0].fs:      # kit: 76 Hz in band; fan: 105 Hz filtered out
        got = np.mean([line(r, bpfo)[1] for r in rec["faulty-bearing"]])
        assert got > 4 * np.mean([line(r, bpfo)[1] for r in rec["normal"]])

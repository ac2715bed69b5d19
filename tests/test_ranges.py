"""Range analysis (host.ranges) and ``rotorfdi ranges``: the recorded variables are the ones
their names say, checked against oracles computed independently of the recorder (numpy ADC
scaling, scipy's state-space simulation of the SVF, the textbook RLS denominator from the
recorded U D U^T, numpy window statistics, the compiled float64 chain); the proposed Q format
in closed form with fractions; a dynamic range beyond the word flagged; the command's table,
JSON and bad input.

Fixture: two 2.5 s rotor-kit simulations through crafted float64 tables (window 32, the
project's default front end: UD RLS, signal features), as tests/test_cmd_run.py builds them.
"""

import json
import math
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
import scipy.signal

from dsp.rls import tri_index
from dsp.sonfin_tables import SonfinNetwork
from dsp.svf import svf_design
from dsp.trace.compiled_chain import ct_run
from firmware_model.adc import AdcConfig, adc_codes
from firmware_model.loader import load_file
from firmware_model.program import chain_config
from firmware_model.tables import FeatureSelection, InputScaling
from host import cli
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.ranges import PERCENTILE, VariableRange, integer_bits, propose, record, summarize
from host.recording import read_recording, write_recording
from host.sim import simulate

SECONDS, WINDOW = 2.5, 32


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    d = tmp_path_factory.mktemp("ranges")
    cfg = default_config(window=WINDOW)
    idx = (0, 8)
    rng = np.random.default_rng(1)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=rng.normal(size=(2, 2, 3)),
                        term_mask=np.ones((2, 2, 2), dtype=bool), labels=("normal", "imbalance"))
    sel = FeatureSelection(idx, tuple(feature_names("ct")[i] for i in idx))
    image = export_tables(net, config=cfg, selection=sel,
                          scaling=InputScaling(np.array([150.0, 0.2]), np.array([0.1, 10.0])),
                          number_format="float64")
    (d / "t.rfdi").write_bytes(image)
    paths = [write_recording(simulate("rotor-kit", c, seconds=SECONDS, seed=i), d / f"{c}.csv")
             for i, c in enumerate(("normal", "imbalance"))]
    recs = [read_recording(p) for p in paths]
    tables = load_file(d / "t.rfdi", pipeline=True)
    values, unnamed = record(recs, tables)
    per_call = {n: np.stack(v) for n, v in values.items() if all(a.shape == (2,) for a in v)}
    return d, tables, recs, values, per_call, unnamed


def _same_range(recorded, oracle: np.ndarray) -> None:
    """The recorded variable's summary equals numpy's of the oracle values, exactly."""
    got, mag = summarize("x", np.concatenate(recorded)), np.abs(oracle.ravel())
    assert got.count == mag.size
    assert got.max_abs == mag.max()
    assert got.p_high == np.percentile(mag, PERCENTILE)
    assert got.min_nonzero == mag[mag > 0].min()


def test_every_scratch_store_named(kit):
    assert kit[5] == 0


def test_acquisition_words_are_the_adc_codes_scaled(kit):
    _, _, recs, values, per_call, _ = kit
    adc = AdcConfig()
    for ch in ("y1", "y2"):
        codes = np.stack([adc_codes(getattr(r, ch), adc).codes for r in recs], 1)
        oracle = codes.astype(np.float64) * adc.um_per_code
        np.testing.assert_array_equal(per_call[f"io.{ch}"], oracle)
        _same_range(values[f"io.{ch}"], oracle)


def test_svf_states_are_scipys_state_space_simulation(kit):
    _, tables, _, values, per_call, _ = kit
    fdi = tables.config
    des = svf_design(order=fdi.svf_order, cutoff=fdi.svf_cutoff, fs=fdi.fs, method=fdi.svf_method)
    n = fdi.svf_order
    for ch in ("y1", "y2"):
        u = per_call[f"io.{ch}"]
        got = np.stack([per_call[f"chain.svf.{ch}.{j}"] for j in range(n)], -1)
        for b in range(u.shape[1]):            # stored after sample k: x[k+1]
            _, _, x = scipy.signal.dlsim((des.a_d, np.reshape(des.b_d, (n, 1)), np.eye(n),
                                          np.zeros((n, 1)), 1.0 / fdi.fs), np.append(u[:, b], 0.0))
            scale = np.abs(x).max()
            # dlsim's matrix products sum in another order: a few ulps per step, not growing
            # on a stable filter (|eig(Ad)| <= 0.70); bound 1e-13 relative to the largest
            # state, measured 8e-16
            assert np.abs(got[:, b] - x[1:]).max() <= 1e-13 * scale
    # the summary of exactly those values (the ranges test of the recorder's bookkeeping)
    _same_range(values["chain.svf.y1.2"], per_call["chain.svf.y1.2"])


def test_rls_denominator_is_lam_plus_psi_p_psi_from_the_recorded_factors(kit):
    """alpha_d (UD form) = lam + psi(k)^T U D U^T(k-1) psi(k): psi from the recorded SVF words
    of the sample before (the regressors of ct_step), U and D from the recorded p slots."""
    _, tables, _, _, pc, _ = kit
    fdi, d = tables.config, 4
    assert fdi.rls_form == "ud"
    for i, ch in enumerate(("y1", "y2")):
        psi = np.stack([pc[f"chain.svf.{ch}.2"], pc[f"chain.svf.{ch}.1"], pc["chain.svf.uc.0"],
                        pc["chain.svf.us.0"]], -1)[:-1]                 # (K-1, B, d)
        u = np.zeros(psi.shape[:2] + (d, d))
        dd = np.zeros(psi.shape[:2] + (d,))
        for s, (a, b) in enumerate(tri_index(d)):
            w = pc[f"chain.rls{i}.p{s}"][:-1]
            if a == b:
                u[..., a, a], dd[..., a] = 1.0, w
            else:
                u[..., a, b] = w
        p = np.einsum("kbij,kbj,kblj->kbil", u, dd, u)
        den = fdi.lam + np.einsum("kbi,kbij,kbj->kb", psi, p, psi)
        got = pc[f"chain.rls{i}.alpha{d}"][1:]
        # the UD recursion and the full quadratic form round differently: relative error
        # ~ kappa(P) eps, kappa(P) <= 4e4 here (8e-12); bound 1e-9, measured 4e-14
        assert np.abs(got / den - 1).max() <= 1e-9
        np.testing.assert_array_equal(pc[f"chain.rls{i}.recip_alpha{d}"], 1.0 / pc[
            f"chain.rls{i}.alpha{d}"])


def test_ud_scratch_f_and_k_follow_their_definitions(kit):
    """f_j = psi_j + sum_i<j U_ij psi_i (U of the sample before) and the gain's last k_i:
    theta_i(k) - theta_i(k-1) = k_i eps(k) / alpha_d -- the UD schedule's scratch names."""
    _, _, _, values, pc, _ = kit
    d = 4
    slot = {ij: s for s, ij in enumerate(tri_index(d))}
    for i, ch in enumerate(("y1", "y2")):
        psi = [pc[f"chain.svf.{ch}.2"], pc[f"chain.svf.{ch}.1"], pc["chain.svf.uc.0"],
               pc["chain.svf.us.0"]]
        for j in range(1, d):
            f = psi[j][:-1] + sum(pc[f"chain.rls{i}.p{slot[(a, j)]}"][:-1] * psi[a][:-1]
                                  for a in range(j))
            # d terms of O(max |psi|) summed in another order: bound 1e-12 relative to the
            # largest, measured 1.6e-16
            got = pc[f"chain.rls{i}.f{j}"][1:]
            assert np.abs(got - f).max() <= 1e-12 * np.abs(f).max()
        step = pc[f"chain.rls{i}.recip_alpha{d}"] * pc[f"chain.eps{i}"]
        for m in range(d):
            k = np.stack(values[f"chain.rls{i}.k{m}"]).reshape(len(step), d - m, 2)[:, -1]
            dtheta = np.diff(pc[f"chain.rls{i}.theta{m}"], axis=0, prepend=0.0)
            # theta + k r eps rounds once (ulp of theta); bound 1e-12 of max |theta|,
            # measured 1.3e-16
            scale = np.abs(pc[f"chain.rls{i}.theta{m}"]).max()
            assert np.abs(k * step - dtheta).max() <= 1e-12 * scale


def test_theta_and_residuals_are_the_compiled_chains(kit):
    """The compiled float64 chain (dsp.trace.compiled_chain, bit-identical to the counting path) fed
    with the recorded acquisition and keyphasor words gives the recorded theta and eps."""
    _, tables, _, _, pc, _ = kit
    cfg = chain_config(tables.config)
    assert cfg.speed_unit == 1.0
    rec = {"y1": pc["io.y1"], "y2": pc["io.y2"], "phi": pc["keyphasor.phi"],
           "dphi": pc["keyphasor.dphi"], "ddphi": pc["keyphasor.ddphi"]}
    from dsp.formats import make_arith
    _, theta, eps = ct_run(rec, cfg, ar=make_arith("float64"), engine="interp", residuals=True)
    for i in range(2):
        for j in range(4):
            np.testing.assert_array_equal(pc[f"chain.rls{i}.theta{j}"], theta[:, i, j])
        np.testing.assert_array_equal(pc[f"chain.eps{i}"], eps[:, i])


def test_window_words_are_numpys_window_statistics(kit):
    _, tables, _, values, pc, _ = kit
    settle = int(round(2.0 * tables.config.fs))
    omega = pc["coefficients.omega01"]                    # recorded from the settling time on
    n_win = omega.shape[0] // WINDOW
    blocks = omega[:n_win * WINDOW].reshape(n_win, WINDOW, -1)
    assert omega.shape[0] == pc["io.y1"].shape[0] - settle
    # Welford's and numpy's two-pass std round differently: relative error ~ N kappa eps,
    # kappa = |mean| / std <= 3.8e4 here (Chan, Golub & LeVeque): 2.6e-10 = the bound;
    # measured 1.4e-12
    np.testing.assert_allclose(pc["window.std.omega01"], blocks.std(axis=1, ddof=1),
                               rtol=2.6e-10)
    # the running mean's error ~ N eps = 7e-15 (the bound); measured 8e-16
    np.testing.assert_allclose(pc["window.mean.omega01"][WINDOW - 1::WINDOW],
                               blocks.mean(axis=1), rtol=7e-15)
    inv = np.concatenate(values["window.inv_n"])          # one 1/n per sample for all lanes
    np.testing.assert_array_equal(inv, 1.0 / (np.arange(omega.shape[0]) % WINDOW + 1))


@pytest.mark.parametrize("word", [16, 24, 32])
@pytest.mark.parametrize("guard", [0, 2, 3])
@pytest.mark.parametrize("top", [1.0, 0.75, 2.0 ** -10, 182.645, 1005.3, 3.1e4, 0.0049])
def test_format_holds_the_max_with_exactly_guard_bits(word, guard, top):
    p = propose(VariableRange("v", 1, top, top, top / 8, False), word=word, guard=guard)
    m, x = p.int_bits, Fraction(top)
    assert p.frac == word - m and p.qformat == f"Q{m}.{word - m}"
    # m - 1 magnitude bits: max * 2**guard fits below 2**(m - 1), one guard bit more would not
    assert x * 2 ** guard <= Fraction(2) ** (m - 1) < x * 2 ** (guard + 1)
    assert guard <= p.headroom < guard + 1
    assert math.isclose(p.resolution_bits, math.log2(top / 8) + p.frac)


def test_integer_bits_is_ceil_log2_exactly():
    for x in (1.0, 2.0, 0.5, 3.0, 1000.0, 1024.0, 1025.0, 2.0 ** -30, 0.3):
        k = integer_bits(x)
        assert Fraction(2) ** (k - 1) < Fraction(x) <= Fraction(2) ** k


def test_dynamic_range_beyond_word_minus_guard_is_flagged():
    r = VariableRange("rls.recip", 10, 1.0, 1.0, 2.0 ** -30, False)      # 30 bits exactly
    assert propose(r, word=32, guard=2).fits
    assert not propose(r, word=32, guard=3).fits
    assert not propose(r, word=24, guard=2).fits


def test_covariance_factors_need_more_than_16_bits(kit):
    """On the kit, the UD diagonal starts at p0 = 1000 and decays by decades: one 16-bit
    format cannot hold it; the acquisition word (a 12-bit ADC) fits."""
    _, _, _, values, _, _ = kit
    d0 = summarize("chain.rls0.p0", np.concatenate(values["chain.rls0.p0"]))
    assert d0.dynamic_bits > 14 and not propose(d0, word=16).fits
    y1 = summarize("io.y1", np.concatenate(values["io.y1"]))
    assert propose(y1, word=16).fits


def _cli(argv, capsys):
    code = cli.main(["ranges", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_command_json_and_table(kit, capsys):
    d, _, recs, values, _, _ = kit
    paths = [str(d / "normal.csv"), str(d / "imbalance.csv")]
    code, out, _ = _cli([*paths, "--tables", str(d / "t.rfdi"), "--word", "16", "--json"],
                        capsys)
    assert code == 0
    got = json.loads(out)
    by = {v["name"]: v for v in got["variables"]}
    assert set(by) == set(values) and got["word"] == 16 and got["guard"] == 3   # the default
    for name, v in values.items():
        r = summarize(name, np.concatenate(v))
        got = by[name]
        assert (got["count"], got["max_abs"], got["p99_99"], got["min_nonzero"]) == \
            (r.count, r.max_abs, r.p_high, r.min_nonzero)
        assert got["format"] == propose(r, word=16, guard=3).qformat
    assert by["chain.rls0.p0"]["fits"] is False and by["chain.rls0.p0"]["needs"]
    code, out, _ = _cli([str(d), "--tables", str(d / "t.rfdi")], capsys)
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("chain.rls0.recip_alpha4 "))
    r = summarize("r", np.concatenate(values["chain.rls0.recip_alpha4"]))
    assert propose(r, guard=3).qformat in row.split()


@pytest.mark.parametrize("argv, needle", [
    (["--word", "20"], "--word"), (["--guard", "31"], "--guard")])
def test_bad_word_or_guard_is_one_line(kit, capsys, argv, needle):
    d = kit[0]
    code, out, err = _cli([str(d / "normal.csv"), "--tables", str(d / "t.rfdi"), *argv], capsys)
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1 and needle in err


def test_bad_tables_is_one_line_naming_the_file(kit, capsys, tmp_path):
    bad = tmp_path / "bad.rfdi"
    bad.write_bytes(b"not tables")
    code, out, err = _cli([str(kit[0] / "normal.csv"), "--tables", str(bad)], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1 and "bad.rfdi" in err


@pytest.fixture(scope="module")
def short_kit(kit):
    """The kit's tables and its recordings' first second (1 s: the replay's cost is per
    sample)."""
    _, tables, recs, *_ = kit
    n = int(tables.config.fs)
    cut = [replace(r, y1=r.y1[:n], y2=r.y2[:n],
                   keyphasor=r.keyphasor[r.keyphasor < r.t0 + n / r.fs]) for r in recs]
    return tables, cut


def test_fixed_replay_saturates_a_narrow_variable_and_counts_it_by_name(short_kit):
    """io.y1 in Q4.4 (range [-8, 7.9375], lsb 1/16): the replayed words are the ADC codes
    scaled (numpy) rounded half up to 1/16 and clipped; the saturations are counted under
    io.y1 alone, one per element beyond the range; every variable the float64 run records is
    named in the fixed run too."""
    tables, recs = short_kit
    from dsp.formats.fixed import QFormat
    from host.ranges import replay_fixed
    run = replay_fixed(recs, tables, QFormat(64, 40), {"io.y1": QFormat(8, 4)})
    adc = AdcConfig()
    x = np.stack([adc_codes(r.y1, adc).codes for r in recs], 1) * adc.um_per_code
    want = np.floor(x * 16 + 0.5) / 16
    sat = (want > 7.9375) | (want < -8)
    assert sat.any() and not sat.all()
    np.testing.assert_array_equal(np.stack(run.values["io.y1"]), np.clip(want, -8, 7.9375))
    assert run.overflows == {"io.y1": int(sat.sum())}
    assert set(run.values) == set(record(recs, tables)[0])
    assert run.unnamed == 0 and len(run.decisions) == len(recs)


def test_the_target_runs_the_per_variable_formats_of_its_tables(short_kit):
    """A fixed image with io.y1 in Q4.4: the target itself (rotorfdi run's firmware, not a
    host replay) saturates io.y1 where numpy says it leaves [-8, 7.9375] -- its overflow
    events are those plus the working format's own (the replay's count) -- its decisions are
    the replay's, and the requantizing shifts are charged: the acquire kernel costs more
    cycles than with no per-variable format."""
    from dsp.formats.fixed import QFormat
    from firmware_model.loader import load_tables
    from firmware_model.tables import VarFormat
    from firmware_model.target import Target, TargetConfig
    from host.ranges import replay_fixed
    tables, recs = short_kit
    net, sel, sc = tables.network, tables.selection, tables.scaling

    def target_run(var_formats):
        image = export_tables(net, config=tables.config, selection=sel, scaling=sc,
                              number_format="q24.40", var_formats=var_formats)
        target = Target(TargetConfig(engine="counting"))
        target.boot(image)
        return target.run(recs)

    narrow = [VarFormat("io.y1", QFormat(8, 4), 7.9)]
    trace = target_run(narrow)
    run = replay_fixed(recs, load_tables(export_tables(
        net, config=tables.config, selection=sel, scaling=sc, number_format="q24.40",
        var_formats=narrow)), QFormat(64, 40), {"io.y1": QFormat(8, 4)})
    adc = AdcConfig()
    x = np.stack([adc_codes(r.y1, adc).codes for r in recs], 1) * adc.um_per_code
    sat = int(np.sum((np.floor(x * 16 + 0.5) / 16 > 7.9375) | (np.floor(x * 16 + 0.5) < -128)))
    assert sat > 0 and run.overflows == {"io.y1": sat}
    assert trace.events["overflow"] == sat + run.working_overflows
    by_stream = [[w.decision for w in trace.windows if w.stream == i] for i in range(len(recs))]
    assert by_stream == [list(d) for d in run.decisions]
    wide = target_run([VarFormat("io.y1", QFormat(64, 40), 7.9)])
    assert trace.kernels["acquire"].mean > wide.kernels["acquire"].mean


def test_sqnr_db_is_signal_over_noise_power_in_closed_form():
    from host.ranges import sqnr_db
    ref = {"a": [np.ones(50), np.ones(50)], "b": [np.array([3.0, -4.0])],
           "c": [np.zeros(3)], "d": [np.zeros(2)]}
    got = {"a": [np.ones(50) + 0.1, np.ones(50) - 0.1], "b": [np.array([3.0, -4.0])],
           "c": [np.zeros(3)], "d": [np.array([0.0, 1e-3])]}
    s = sqnr_db(ref, got)
    assert s["a"] == pytest.approx(20.0, abs=1e-12)   # 100 / (100 * 0.01): float sums, ~1e-14
    assert s["b"] is None and s["c"] is None and s["d"] == -math.inf
    assert list(sqnr_db(ref, got, ["b"])) == ["b"]


def test_run_json_reports_overflow_events_per_variable_and_feature_sqnr(short_kit, tmp_path,
                                                                        capsys):
    """Tables declaring io.y1 in Q4.4 from a training max |x| of 7.9: the run's fixed replay
    counts io.y1's saturations, one per element beyond [-8, 7.9375] by numpy; --check gives
    the float64 agreement and an SQNR for every window-end feature word."""
    from dsp.formats.fixed import QFormat
    from firmware_model.tables import VarFormat
    from host.ranges import FEATURE_PREFIXES
    tables, recs = short_kit
    net, sel, sc = tables.network, tables.selection, tables.scaling
    path = tmp_path / "pv.rfdi"
    path.write_bytes(export_tables(net, config=tables.config, selection=sel, scaling=sc,
                                   number_format="q24.40",
                                   var_formats=[VarFormat("io.y1", QFormat(8, 4), 7.9),
                                                VarFormat("window.s.xi1", QFormat(64, 40),
                                                          0.0048)]))
    files = [write_recording(r, tmp_path / f"r{i}.csv") for i, r in enumerate(recs)]
    assert cli.main(["run", "--tables", str(path), *map(str, files), "--json", "--check"]) == 0
    pv = json.loads(capsys.readouterr().out)["per_variable"]
    adc = AdcConfig()
    x = np.stack([adc_codes(r.y1, adc).codes for r in recs], 1) * adc.um_per_code
    want = np.floor(x * 16 + 0.5) / 16
    assert pv["overflow_events"] == {"io.y1": int(np.sum((want > 7.9375) | (want < -8)))}
    assert pv["working_format"] == "Q24.40" and pv["normalised"] == []
    assert 0.0 <= pv["agreement_with_float64"] <= 1.0
    names = set(record(recs, tables)[0])
    assert set(pv["feature_sqnr_db"]) == {n for n in names if n.startswith(FEATURE_PREFIXES)}
    assert cli.main(["run", "--tables", str(path), *map(str, files)]) == 0
    assert (f"this run: {pv['overflow_events']['io.y1']} overflow events at the variables' "
            "stores") in capsys.readouterr().out

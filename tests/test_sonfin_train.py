"""host.sonfin training: accuracy, structure, determinism, each learning rule against its math."""

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.sonfin import quantize_network, recall_batch
from host.sonfin import TrainingError, render_training_report, train_sonfin
from host.sonfin.learning import ConsequentRls, premise_gradient
from host.sonfin.model import SonfinModel, forward, regressors
from host.sonfin.structure import select_terms, similarity

LABELS = tuple(f"c{k}" for k in range(6))


def _gaussian_classes(seed, n_per=128, spread=3.5):
    """6 classes x 4 features x 128 samples, unit-variance Gaussians around random means."""
    rng = np.random.default_rng(seed)
    means = rng.normal(0.0, spread, (6, 4))
    X = np.concatenate([m + rng.normal(size=(n_per, 4)) for m in means])
    return X, np.repeat(np.arange(6), n_per)


def _split(X, y, seed):
    """Stratified 70/30 split, z-scored with the training statistics."""
    rng = np.random.default_rng(seed)
    tr = np.concatenate([rng.permutation(np.flatnonzero(y == c))[: int(0.7 * np.sum(y == c))]
                         for c in np.unique(y)])
    te = np.setdiff1d(np.arange(len(y)), tr)
    mu, sd = X[tr].mean(axis=0), X[tr].std(axis=0)
    return (X[tr] - mu) / sd, y[tr], (X[te] - mu) / sd, y[te]


@pytest.fixture(scope="module")
def trained():
    Xtr, ytr, Xte, yte = _split(*_gaussian_classes(0), seed=1)
    net, rep = train_sonfin(Xtr, ytr, labels=LABELS, rng=np.random.default_rng(2))
    return net, rep, Xtr, ytr, Xte, yte


def _recall64(net, X):
    ar = make_arith("float64")
    return recall_batch(ar, quantize_network(ar, net), X)[0]


def test_train_synthetic_six_classes_held_out_accuracy(trained):
    net, rep, _, _, Xte, yte = trained
    acc = np.mean(_recall64(net, Xte).argmax(axis=1) == yte)
    assert acc >= 0.9
    assert 6 <= net.n_rules <= 100
    assert rep.rules_total[-1] == net.n_rules == sum(rep.rules_created)
    assert rep.elapsed_s > 0 and rep.epochs == 10


def test_train_forward_equals_dsp_float64_recall(trained):
    """One definition of the math: the trainer's forward pass is the recall kernel in float64."""
    net, _, _, _, Xte, _ = trained
    model = SonfinModel(net.n_inputs, net.n_outputs, net.mf_centre, net.mf_width, net.mf_input,
                        net.rule_mf, net.term_mask[0], net.consequent, net.lt)
    np.testing.assert_allclose(forward(model, Xte).y, _recall64(net, Xte), rtol=1e-12, atol=1e-12)


def test_train_same_seed_identical_network_other_seed_differs():
    Xtr, ytr, _, _ = _split(*_gaussian_classes(4, n_per=40), seed=1)
    kw = dict(labels=LABELS, epochs=3)
    a, ra = train_sonfin(Xtr, ytr, rng=np.random.default_rng(7), **kw)
    b, rb = train_sonfin(Xtr, ytr, rng=np.random.default_rng(7), **kw)
    c, _ = train_sonfin(Xtr, ytr, rng=np.random.default_rng(8), **kw)
    for f in ("mf_input", "mf_centre", "mf_width", "rule_mf", "consequent", "term_mask"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert ra.mse == rb.mse
    assert not (a.n_rules == c.n_rules and np.array_equal(a.mf_centre, c.mf_centre))


def test_train_similarity_check_reuses_sets_and_prevents_near_duplicates():
    Xtr, ytr, _, _ = _split(*_gaussian_classes(0), seed=1)
    kw = dict(labels=LABELS, epochs=1, eta=0.0)           # no BP: sets stay where they were made
    net, rep = train_sonfin(Xtr, ytr, rng=np.random.default_rng(2), rho=0.8, **kw)
    assert rep.sets_reused[0] > 0 and len(net.mf_centre) < net.n_rules * net.n_inputs
    for j in range(net.n_inputs):
        k = np.flatnonzero(net.mf_input == j)
        e = similarity(net.mf_centre[k, None], net.mf_width[k, None],
                       net.mf_centre[None, k], net.mf_width[None, k])
        assert np.all(e[~np.eye(len(k), dtype=bool)] <= 0.8)
    never, rep1 = train_sonfin(Xtr, ytr, rng=np.random.default_rng(2), rho=1.0, **kw)
    assert rep1.sets_reused[0] == 0 and len(never.mf_centre) == never.n_rules * never.n_inputs


def test_train_one_relevant_input_grows_sets_only_along_it():
    rng = np.random.default_rng(5)
    n = 64
    X = np.column_stack([np.r_[rng.normal(-2, 0.1, n), rng.normal(2, 0.1, n)],
                         rng.normal(0, 0.01, 2 * n)])
    net, rep = train_sonfin(X, np.repeat([0, 1], n), labels=("a", "b"),
                            rng=np.random.default_rng(0), epochs=3)
    assert rep.sets_per_input[-1] == (2, 1) and net.n_rules == 2
    assert rep.accuracy[-1] == 1.0


def test_similarity_closed_form_matches_triangle_integration():
    grid = np.linspace(-10, 10, 200_001)
    tri = lambda m, s: np.maximum(0.0, 1 - np.abs(grid - m) / (np.sqrt(np.pi) * s))  # noqa: E731
    for m1, s1, m2, s2 in [(0, 1, 0, 1), (0, 1, 0.5, 1), (0, 1, 0.3, 0.4), (1, 0.5, -0.2, 2),
                           (0, 1, 5, 1), (0.0, 0.7, 0.0, 0.2)]:
        a, b = tri(m1, s1), tri(m2, s2)
        want = np.minimum(a, b).sum() / np.maximum(a, b).sum()
        assert similarity(m1, s1, m2, s2) == pytest.approx(want, abs=1e-4)
        assert similarity(m2, s2, m1, s1) == pytest.approx(want, abs=1e-4)


def _one_rule_model(x_dim=2, outputs=1):
    m = SonfinModel.empty(x_dim, outputs)
    m.centre, m.width = np.zeros(x_dim), np.full(x_dim, 50.0)
    m.mf_input, m.rule_mf = np.arange(x_dim), np.arange(x_dim)[None]
    m.terms, m.a = np.zeros((1, x_dim), dtype=bool), np.zeros((outputs, 1, 1 + x_dim))
    return m


@pytest.mark.parametrize("slope, expect", [(0.0, []), (0.3, [(0, 0)])])
def test_term_growth_adds_only_significant_terms(slope, expect):
    """d = 0.5 + slope x_0 (+ noise): the singleton suffices at slope 0; x_0 (not x_1) otherwise."""
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (200, 2))
    D = (0.5 + slope * X[:, 0] + 0.01 * rng.normal(size=200))[:, None]
    model = _one_rule_model()
    phi = forward(model, X).phi
    order = np.array([[0, 0]])
    theta = np.linalg.lstsq(regressors(phi, X, order), D, rcond=None)[0]
    added = select_terms(model, phi, X, D, order, theta, threshold=0.02)
    assert [(i, j) for i, j, _ in added] == expect
    assert model.terms.tolist() == [[bool(expect), False]]


def test_rls_equals_batch_weighted_least_squares_on_fixed_structure():
    """RLS from theta0, S0 = alpha I, forgetting lam minimizes
    sum_k lam**(N-k) ||d_k - theta^T psi_k||**2 + lam**N ||theta - theta0||**2 / alpha."""
    rng = np.random.default_rng(7)
    n_par, o, n, lam, alpha = 5, 3, 60, 0.97, 100.0
    Psi, Dm = rng.normal(size=(n, n_par)), rng.normal(size=(n, o))
    rls = ConsequentRls(o, lam=lam, alpha=alpha)
    theta0 = rng.normal(size=(n_par, o))
    for p in range(n_par):
        rls.grow(0, p, theta0[p])
    for k in range(n):
        rls.update(Psi[k], Dm[k])
    w = lam ** (n - 1 - np.arange(n))
    prior = lam**n / alpha
    A = (Psi * w[:, None]).T @ Psi + prior * np.eye(n_par)
    want = np.linalg.solve(A, (Psi * w[:, None]).T @ Dm + prior * theta0)
    np.testing.assert_allclose(rls.theta, want, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("lt", [False, True], ids=["plain", "lt"])
def test_premise_gradient_matches_finite_differences(trained, lt):
    net, _, Xtr, ytr, _, _ = trained
    model = SonfinModel(net.n_inputs, net.n_outputs, net.mf_centre.copy(), net.mf_width.copy(),
                        net.mf_input, net.rule_mf, net.term_mask[0], net.consequent,
                        np.eye(net.n_inputs) + 0.05 if lt else None)
    x, d = Xtr[3] * 0.7, np.eye(6)[ytr[3]]
    g = premise_gradient(model, x, d)

    def loss():
        return 0.5 * np.sum((d - forward(model, x[None]).y[0]) ** 2)

    for name, grad in [("centre", g.centre), ("width", g.width)] + ([("lt", g.lt)] if lt else []):
        arr, num = getattr(model, name), np.zeros_like(grad)
        for idx in np.ndindex(arr.shape):
            h = 1e-6 * max(1.0, abs(arr[idx]))
            keep = arr[idx]
            arr[idx] = keep + h; up = loss()
            arr[idx] = keep - h; down = loss()
            arr[idx] = keep
            num[idx] = (up - down) / (2 * h)
        assert np.max(np.abs(num)) > 1e-4, name            # the pattern really moves the premises
        np.testing.assert_allclose(grad, num, rtol=1e-5, atol=1e-8 * np.max(np.abs(num)))


def test_train_linear_transform_option_learns_r(trained):
    _, _, Xtr, ytr, Xte, yte = trained
    net, _ = train_sonfin(Xtr, ytr, labels=LABELS, rng=np.random.default_rng(2), epochs=4,
                          linear_transform=True, eta_lt=0.01)
    assert net.lt is not None and not np.allclose(net.lt, np.eye(4))
    assert np.mean(_recall64(net, Xte).argmax(axis=1) == yte) >= 0.9


def test_train_report_renders_one_line_per_epoch(trained):
    _, rep, *_ = trained
    lines = render_training_report(rep).splitlines()
    assert len(lines) == rep.epochs + 2 and lines[-1].startswith("elapsed")
    assert lines[1].split()[:3] == ["1", str(rep.rules_created[0]), str(rep.rules_total[0])]


@pytest.mark.parametrize("X, y, labels, match", [
    (np.array([[np.nan, 1.0], [0.0, 1.0]]), np.array([0, 1]), ("a", "b"), r"column\(s\) \[0\]"),
    (np.zeros((2, 2)), np.array([0, 0]), ("a", "b"), "class.*'b'"),
    (np.zeros((2, 2)), np.array([0, 2]), ("a", "b"), "class indices"),
    (np.zeros((2, 2)), np.array([0, 0]), ("a",), "at least 2"),
])
def test_train_bad_input_is_named(X, y, labels, match):
    with pytest.raises(ValueError, match=match):
        train_sonfin(X, y, labels=labels, rng=np.random.default_rng(0))


def test_train_divergence_is_reported():
    """A back-propagation rate of 1e300 throws the centres to infinity in the first epoch."""
    X, y = np.array([[0.0], [1.0], [2.0], [3.0]]), np.array([0, 1, 0, 1])
    with pytest.raises(TrainingError, match="diverged"):
        train_sonfin(X, y, labels=("a", "b"), rng=np.random.default_rng(0), eta=1e300, epochs=2)


@pytest.mark.parametrize("kw, match", [(dict(f_in=1.5), "f_in must be in"),
                                       (dict(epochs=0), "epochs must be"),
                                       (dict(sigma_init=-1.0), "sigma_init must be"),
                                       (dict(lam=0.0), "lam must be")])
def test_train_bad_hyperparameter_is_named(kw, match):
    with pytest.raises(ValueError, match=match):
        train_sonfin(np.zeros((2, 1)), np.array([0, 1]), labels=("a", "b"),
                     rng=np.random.default_rng(0), **kw)


def test_train_iris_through_c3x_tables_with_scaling():
    """scikit-learn's bundled iris, stratified 50/50: host z-scoring fitted on the training half,
    then the raw features through c3x tables that carry the scaling (0.947 measured, 22 rules)."""
    from sklearn import datasets  # in the test extra

    from host.scaling import fit_scaling
    X, y = datasets.load_iris(return_X_y=True)
    rng = np.random.default_rng(0)
    tr = np.concatenate([rng.permutation(np.flatnonzero(y == c))[:25] for c in range(3)])
    te = np.setdiff1d(np.arange(len(y)), tr)
    sc = fit_scaling(X[tr], ["sepal_l", "sepal_w", "petal_l", "petal_w"])
    net, _ = train_sonfin(sc.apply(X[tr]), y[tr], labels=("setosa", "versicolor", "virginica"),
                          rng=np.random.default_rng(0))
    ar = make_arith("c3x")
    scores, _ = recall_batch(ar, quantize_network(ar, net, offset=sc.offset, scale=sc.scale), X[te])
    assert np.mean(scores.argmax(axis=1) == y[te]) >= 0.9
    assert net.n_rules <= 30

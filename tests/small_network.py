"""A small SONFIN network of a chosen shape, for the tests that count its recall's cycles."""

import numpy as np

from dsp.sonfin_tables import SonfinNetwork

LABELS = ("normal", "imbalance")


def small_net(n, r, *, terms=0, lt=False, seed=0) -> SonfinNetwork:
    """n inputs, one membership function per rule and input (M = n r), r rules, 2 outputs,
    ``terms`` consequent terms (the first ones of output 0), with the linear transform
    ``lt``."""
    rng = np.random.default_rng(seed)
    o = len(LABELS)
    mask = np.zeros((o, r, n), dtype=bool)
    mask.reshape(-1)[:terms] = True
    cons = rng.normal(size=(o, r, 1 + n))
    cons[:, :, 1:][~mask] = 0.0
    return SonfinNetwork(mf_input=np.repeat(np.arange(n), r), mf_centre=rng.normal(size=n * r),
                         mf_width=1.0 + rng.random(n * r),
                         rule_mf=np.array([[j * r + i for j in range(n)] for i in range(r)]),
                         consequent=cons, term_mask=mask, labels=LABELS,
                         lt=np.eye(n) + 0.1 if lt else None)

"""The verification picture: success rates binned by factor, a PNG written whole."""

import numpy as np

from mjcplan.envs.uncertainty import Uncertainty, draw
from mjcplan.files.factorplot import binned_rates, plot_factors


def test_binned_rates_count_each_bin():
    values = np.array([0.0, 0.1, 0.9, 1.0])
    ok = np.array([1.0, 1.0, 0.0, 1.0])
    centres, rates = binned_rates(values, ok, bins=2)
    assert np.allclose(centres, [0.25, 0.75]) and np.allclose(rates, [1.0, 0.5])
    assert binned_rates(np.ones(3), np.array([1.0, 0.0, 0.0]))[1][0] == 1 / 3


def test_the_picture_is_a_png(tmp_path):
    rows = [{"ok": k % 3 != 0, "perturbation": draw(Uncertainty(), 0, k).to_dict()} for k in range(12)]
    out = plot_factors(rows, tmp_path / "factors.png", "12 trials")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not list(tmp_path.glob(".*tmp*"))

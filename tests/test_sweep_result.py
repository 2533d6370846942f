"""The result of a sweep: OFAT, Morris, Sobol' and Monte Carlo through the runs table on analytic models, indices.csv and
statistics.csv."""

import csv

import numpy as np
import pytest

import _sweep_models as models
from _sweeps import linear_sweep
from railvib import execution, sweep, sweep_result
from railvib import sensitivity as sa


def test_ofat_sweep_gives_the_src_of_a_linear_model(tmp_path):
    """End to end, table to indices.csv: SRC_i = a_i^2 V(X_i) / sum a_j^2 V(X_j) for models.linear, the same for both outputs."""
    s = sweep.parse_sweep(linear_sweep())
    summary = execution.run(s, tmp_path, model=models.linear, workers=0)
    assert (summary.total, summary.finished, summary.failed, summary.skipped) == (11, 11, 0, 0)
    path = sweep_result.write_result(s, sweep_result.result(s, tmp_path), tmp_path)
    rows = list(csv.DictReader(path.open()))
    assert list(rows[0]) == ["output", "parameter", "measure", "index", "conf"]
    parts = np.array([models.COEFFICIENTS[f.name] ** 2 * f.variance() for f in s.factors])
    for output in ("y", "z"):
        found = [float(r["index"]) for r in rows if r["output"] == output]
        np.testing.assert_allclose(found, parts / parts.sum(), rtol=1e-9)
    assert all(r["conf"] == "" and r["measure"] == "SRC" for r in rows)


def test_morris_sweep_gives_the_elementary_effects_of_a_linear_model(tmp_path):
    """Morris through the sweep: mu_star = |a_i| (high - low) of models.linear exactly, sigma = 0."""
    s = sweep.parse_sweep(linear_sweep(method="morris", samples=6))
    execution.run(s, tmp_path, model=models.linear, workers=0)
    mu, sigma = sweep_result.result(s, tmp_path).indices["y"]
    ranges = np.array([f.high - f.low for f in s.factors])
    np.testing.assert_allclose(mu.values, np.abs([models.COEFFICIENTS[p] for p in s.paths]) * ranges, rtol=1e-9)
    np.testing.assert_allclose(sigma.values, 0.0, atol=1e-6 * mu.values.max())


def test_sobol_sweep_of_the_ishigami_function(tmp_path):
    """Sobol' through the sweep (256 base samples, 1280 runs) evaluates exactly the design's points in order: its indices equal
    those of the Ishigami function on the same points (whose accuracy against the closed form is in test_sensitivity)."""
    lo, hi = models.ISHIGAMI_RANGE
    data = linear_sweep(method="sobol", samples=256, outputs=["y"], resamples=50,
                        parameter=[{"path": p, "low": lo, "high": hi} for p in models.ISHIGAMI_PATHS])
    s = sweep.parse_sweep(data)
    execution.run(s, tmp_path, model=models.ishigami, workers=0)
    found = sweep_result.result(s, tmp_path).indices["y"]
    x = -np.pi + 2 * np.pi * (sweep.design(s).X - lo) / (hi - lo)
    y = np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    expected = sa.sobol(s.factors, y, resamples=50)
    for f, e in zip(found, expected):
        np.testing.assert_allclose(f.values, e.values, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(f.conf, e.conf, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(found[0].values, [0.314, 0.442, 0.0], atol=0.1)


def test_montecarlo_sweep_gives_the_statistics_of_the_seeds(tmp_path):
    """Monte Carlo over seeds 1 ... 20 of a model that returns its seed: mean 10.5, min 1, max 20, median 10.5."""
    s = sweep.parse_sweep(linear_sweep(method="montecarlo", parameter=[], seeds=20))
    execution.run(s, tmp_path, model=models.seed_echo, workers=0)
    res = sweep_result.result(s, tmp_path)
    y = res.statistics["y"]
    assert (y["count"], y["mean"], y["min"], y["max"], y["p50"]) == (20, 10.5, 1, 20, 10.5)
    rows = list(csv.DictReader(sweep_result.write_result(s, res, tmp_path).open()))
    assert [r["output"] for r in rows] == ["y", "z"] and float(rows[0]["std"]) == pytest.approx(np.std(np.arange(1, 21), ddof=1))
    assert rows[1]["std"] == "0.0" and rows[0]["failed"] == "0"
    assert [p.name for p in sweep_result.figures(s, res, tmp_path)] == ["montecarlo_y.png", "montecarlo_z.png"]


def test_cautions_count_failed_runs_and_sobol_intervals_wider_than_their_index(tmp_path):
    """Partial failures are one warning with the count (and, given the sweep's folder, the first's error); a Sobol' index
    whose interval is wider than itself is named."""
    s = sweep.parse_sweep(linear_sweep())
    summary = execution.run(s, tmp_path / "ofat", model=models.fails_above, workers=0)
    lines = sweep_result.cautions(s, sweep_result.result(s, tmp_path / "ofat"), summary.failed, summary.total)
    assert summary.failed == 1 and lines == [f"1 of {summary.total} runs failed (column 'error' of runs.csv): their points are left out "
                                              "of the SRC fits, which may bias the result"]
    (named,) = sweep_result.cautions(s, sweep_result.result(s, tmp_path / "ofat"), summary.failed, summary.total, tmp_path / "ofat")
    assert named.startswith(lines[0] + "; the first: ValueError: pad damping 60000 N s/m is beyond this model")
    lo, hi = models.ISHIGAMI_RANGE
    small = sweep.parse_sweep(linear_sweep(method="sobol", samples=16, outputs=["y"], resamples=50,
                                           parameter=[{"path": p, "low": lo, "high": hi} for p in models.ISHIGAMI_PATHS]))
    execution.run(small, tmp_path / "sobol", model=models.ishigami, workers=0)
    res = sweep_result.result(small, tmp_path / "sobol")
    wide = sweep_result.cautions(small, res, 0, 0)
    expected = sum(np.isfinite(c) and c > abs(v) for ix in res.indices["y"] for v, c in zip(ix.values, ix.conf))
    assert len(wide) == expected >= 1 and all("the interval is wider than the index" in line for line in wide)

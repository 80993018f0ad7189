"""The notebooks of ``analysis/`` and their runner (``python -m analysis``).

The slow tests execute each notebook with nbclient at the small size, through the runner as
``make analysis`` does at full size, and check that every figure is written, is not blank and
shows the colours it should. The fast ones check the committed notebooks (no outputs), the
parameters cell, the kernel (this Python) and the runner's errors.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image
import nbformat
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis import common, runner
from colony.community.agents import ForagerState
from colony.community.model import ColonyModel
from colony.terrain import TerrainParams

FIGURES = {
    "foraging_efficiency": (
        "foraging_food_per_distance",
        "foraging_first_find",
        "foraging_return_ratios",
        "foraging_coverage",
        "foraging_food_over_time",
        "foraging_main_comparison",
    ),
    "exploration": ("exploration_ratios", "exploration_examples", "exploration_figure16"),
}
STRATEGY_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#555555")  # explorer random bug2 omniscient
COLOURS = {
    **{name: STRATEGY_COLOURS for name in FIGURES["foraging_efficiency"]},
    # plans and edge-following successors
    "exploration_ratios": ("#d62728", "#9467bd"),
    # memory (known edges), cut nodes, the way home
    "exploration_examples": ("#1f6fb2", "#d62728", "#2ca02c"),
    # the obstacle, the steps while edge following, the cut nodes steered to
    "exploration_figure16": ("#5b6770", "#9467bd", "#d62728"),
    # explorer, random, bug2: no omniscient in the focused experiment
    "foraging_main_comparison": STRATEGY_COLOURS[:3],
}


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i : i + 2], 16) / 255 for i in (1, 3, 5)])


def _pixels_near(image: np.ndarray, colour: str, tol: float = 0.06) -> int:
    return int(np.count_nonzero(np.abs(image[..., :3] - _rgb(colour)).max(axis=-1) <= tol))


# ---------------------------------------------------------------------- the committed notebooks


@pytest.mark.parametrize("name", runner.NOTEBOOKS)
def test_committed_notebooks_have_no_outputs_and_one_parameters_cell(name):
    nb = nbformat.read(runner.notebook_path(name), as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    for cell in code:
        assert cell.outputs == [], f"{name}: a cell has outputs: {cell.source[:60]!r}"
        assert cell.execution_count is None, f"{name}: a cell has an execution count"
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    names = {}
    exec(tagged[0].source, {}, names)  # the defaults: plain assignments
    assert names == {"SIZE": "full", "OUT": "../results/analysis"}
    # Each figure the tests expect is saved by the notebook under that name.
    text = "\n".join(c.source for c in code)
    for figure in FIGURES[name]:
        assert f'"{figure}"' in text


def test_inject_parameters_replaces_only_the_tagged_cell():
    nb = nbformat.read(runner.notebook_path("exploration"), as_version=4)
    before = [c.source for c in nb.cells]
    runner.inject_parameters(nb, SIZE="small", OUT="/tmp/x")
    changed = [i for i, c in enumerate(nb.cells) if c.source != before[i]]
    assert len(changed) == 1
    assert nb.cells[changed[0]].source == "SIZE = 'small'\nOUT = '/tmp/x'"
    bare = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("SIZE = 1")])
    with pytest.raises(ValueError, match="parameters"):
        runner.inject_parameters(bare, SIZE="small")


@pytest.mark.parametrize("size", ["huge", "", "SMALL"])
def test_a_bad_size_exits_2_naming_the_sizes_and_writes_nothing(tmp_path, size):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "analysis", "--size", size, "--out", str(out)],
        cwd=runner.HERE.parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "--size" in proc.stderr and "small" in proc.stderr and "full" in proc.stderr
    assert repr(size) in proc.stderr
    assert not out.exists()


def test_readme_is_refused_at_small_size_and_when_missing(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("x\n", encoding="utf-8")
    out = tmp_path / "out"
    assert runner.main(["--size", "small", "--out", str(out), "--readme", str(readme)]) == 2
    assert "--readme" in capsys.readouterr().err
    assert runner.main(["--out", str(out), "--readme", str(tmp_path / "nope.md")]) == 2
    assert runner.main(["--out", str(out), "--readme", str(readme)]) == 2  # no markers
    assert "exactly one findings block" in capsys.readouterr().err
    assert not out.exists() and readme.read_text(encoding="utf-8") == "x\n"


def test_copy_findings_replaces_only_the_block_between_the_markers(tmp_path):
    readme = tmp_path / "README.md"
    begin, end = runner.FINDINGS_BEGIN, runner.FINDINGS_END
    readme.write_text(f"# t\n\nbefore\n{begin}\n- old\n- older\n{end}\nafter\n", encoding="utf-8")
    findings = tmp_path / "findings.md"
    findings.write_text("<!-- from a run -->\n- new one\n- new two\n", encoding="utf-8")
    runner.copy_findings(findings, readme)
    assert readme.read_text(encoding="utf-8") == (
        f"# t\n\nbefore\n{begin}\n<!-- from a run -->\n- new one\n- new two\n{end}\nafter\n"
    )
    runner.copy_findings(findings, readme)  # again: the same
    assert readme.read_text(encoding="utf-8").count("new one") == 1
    for bad in (f"{end}\n{begin}\n", f"{begin}\n", f"{begin}{end}{begin}{end}"):
        readme.write_text(bad, encoding="utf-8")
        with pytest.raises(ValueError, match="findings"):
            runner.copy_findings(findings, readme)
        assert readme.read_text(encoding="utf-8") == bad


def test_the_readme_has_one_findings_block():
    text = (runner.HERE.parent / "README.md").read_text(encoding="utf-8")
    assert text.count(runner.FINDINGS_BEGIN) == text.count(runner.FINDINGS_END) == 1
    assert text.index(runner.FINDINGS_BEGIN) < text.index(runner.FINDINGS_END)


def test_an_unknown_notebook_exits_2(tmp_path):
    assert runner.main(["--size", "small", "--out", str(tmp_path), "--only", "nope"]) == 2


# ---------------------------------------------------------------------- the helpers (common.py)

TINY = TerrainParams(
    width=300, height=300, circles=10, min_diameter=30, max_diameter=70, min_gap=10, penetration=10
)
TINY_COLONY = {
    "terrain": TINY,
    "speed": 3.0,
    "view_radius": 30.0,
    "food_patches": 3,
    "food_quantity": 5,
    "max_steps": 60,
}


def test_batch_run_of_the_analysis_colony_ends_on_the_final_state():
    """batch_run's last row is the state after the last step (mesa reads row steps - 1), with
    the trips and the first find of a plain ColonyModel run of the same seed."""
    import mesa

    params = {**{k: [v] for k, v in TINY_COLONY.items()}, "strategy": ["omniscient"], "seed": [3]}
    rows = mesa.batch_run(
        common.AnalysisColony,
        params,
        data_collection_period=7,
        max_steps=60,
        display_progress=False,
    )
    runs, curves, trips = common.run_tables(rows, keys=("strategy", "seed"))
    plain = ColonyModel(**TINY_COLONY, strategy="omniscient", foragers=10, seed=3)
    first = 0 if any(f.known for f in plain.foragers) else None
    while plain.running:
        plain.step()
        if first is None and any(f.known for f in plain.foragers):
            first = plain.steps
    assert len(runs) == 1
    final = runs.iloc[0]
    assert final.steps == plain.steps == 60
    assert final.food_delivered == plain.food_delivered
    assert final.distance_walked == pytest.approx(plain.distance_walked)
    assert final.coverage == pytest.approx(plain.coverage)
    assert final.first_find == first
    assert len(trips) == len(plain.trips)
    assert list(trips.return_length) == [t.return_length for t in plain.trips]
    assert (trips.return_ratio == 1.0).all()  # omniscient: the true shortest path home
    # The state counts follow the run (they once stayed at their step-0 values here).
    for state in ForagerState:
        assert final[f"foragers_{state.value}"] == plain.count_state(state), state
    assert final.foragers_explore < 10
    # No per-forager rows: one row per collected step, the first after step 1.
    assert list(curves.steps) == [*range(1, 60, 7), 60]


def test_t_interval_and_the_cluster_bootstrap():
    mean, low, high, n = common.t_interval([1.0, 2.0, 3.0, float("nan")])
    assert (mean, n) == (2.0, 3)
    assert high - mean == pytest.approx(4.302652729911275 * 1.0 / np.sqrt(3))
    assert mean - low == pytest.approx(high - mean)
    assert common.t_interval([5.0])[:3] == (5.0, 5.0, 5.0)
    assert np.isnan(common.t_interval([])[0])
    # Two runs: one of many trips at 1, one of a single trip at 3; the mean weighs trips, the
    # interval resamples runs, so it spans from all-ones to all-threes.
    values = np.array([1.0] * 9 + [3.0])
    runs_of = np.array([0] * 9 + [1])
    mean, low, high = common.bootstrap_mean(values, runs_of, resamples=4000)
    assert mean == pytest.approx(1.2)
    assert low == pytest.approx(1.0) and high == pytest.approx(3.0)


def test_band_keeps_a_finished_run_at_its_final_value_and_clips():
    curves = pd.DataFrame(
        {
            "RunId": [0, 0, 0, 1, 1],
            "g": ["a"] * 5,
            "steps": [1, 5, 10, 1, 5],  # run 1 ended at step 5
            "coverage": [0.1, 0.5, 0.9, 0.2, 0.6],
        }
    )
    b = common.band(curves, ["g"], "coverage", np.array([1, 5, 10]), bounds=(0, 1))
    assert list(b["mean"]) == pytest.approx([0.15, 0.55, 0.75])
    assert (b.low >= 0).all() and (b.high <= 1).all()
    assert list(b.n) == [2, 2, 2]


# ---------------------------------------------------------------------- computed findings


def _paired_runs(groups: dict, seeds: int, strategies=("explorer", "random")) -> pd.DataFrame:
    """Runs of two strategies over seeds: ``groups[foragers] = (values_a, values_b)``."""
    rows = []
    for n, per_side in groups.items():
        for strategy, values in zip(strategies, per_side, strict=True):
            for seed in range(seeds):
                rows.append({"foragers": n, "strategy": strategy, "seed": seed, "v": values[seed]})
    return pd.DataFrame(rows)


def test_paired_interval_is_the_t_interval_of_the_differences():
    rng = np.random.default_rng(7)
    a = rng.normal(1.0, 1.0, 12)
    b = a - rng.normal(0.3, 0.2, 12)
    mean, low, high, n, p = common.paired_interval(a, b)
    d = a - b
    half = 2.200985160082949 * d.std(ddof=1) / np.sqrt(12)  # t(0.975, 11)
    assert n == 12
    assert mean == pytest.approx(d.mean())
    assert (low, high) == pytest.approx((d.mean() - half, d.mean() + half))
    t = d.mean() / (d.std(ddof=1) / np.sqrt(12))
    assert p == pytest.approx(2 * stats.t.sf(abs(t), 11))
    # A pair with a NaN is dropped; fewer than two pairs: nothing to estimate.
    assert common.paired_interval([1.0, 2.0, np.nan], [0.0, 0.5, 1.0])[3] == 2
    assert np.isnan(common.paired_interval([1.0], [0.0])[1])
    # Equal differences: a zero-width interval at them.
    assert common.paired_interval([2.0, 3.0, 5.0], [1.0, 2.0, 4.0])[:3] == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="equal lengths"):
        common.paired_interval([1.0, 2.0], [1.0])


def test_compare_resolves_disjoint_and_leaves_overlapping_unresolved():
    rng = np.random.default_rng(1)
    noise = rng.normal(0.0, 0.05, size=(3, 2, 8))
    runs = _paired_runs(
        {
            1: (1.0 + noise[0, 0], 1.0 + noise[0, 1]),  # the same mean: overlapping
            2: (2.0 + noise[1, 0], 1.0 + noise[1, 1]),  # a far above b: disjoint
            4: (1.0 + noise[2, 0], 2.0 + noise[2, 1]),  # a far below b
        },
        seeds=8,
    )
    c = common.compare(runs, "v", "explorer", "random")
    assert list(c.table.foragers) == [1, 2, 4]
    assert list(c.table.verdict) == [common.UNRESOLVED, common.ABOVE, common.BELOW]
    assert list(c.table.n) == [8, 8, 8]
    assert c.table["diff"].iloc[1] == pytest.approx(1.0, abs=0.1)
    assert (c.count(common.ABOVE), c.count(common.BELOW), c.count(common.UNRESOLVED)) == (1, 1, 1)
    text = c.sentence()
    assert "explorer above random at 1 of 3 colony sizes (2)" in text
    assert "explorer below random at 1 of 3 colony sizes (4)" in text
    assert "not resolved at 1" in text
    assert "8 seeds" in text and "paired 95 % t-interval" in text


def test_compare_pairs_by_seed_where_the_unpaired_intervals_overlap():
    """The seed's luck is shared by both strategies (correlated): a small steady advantage is
    resolved by pairing although each strategy's own interval is much wider than it."""
    rng = np.random.default_rng(3)
    luck = rng.normal(10.0, 3.0, 10)  # the food of each seed, the same for both strategies
    gain = 0.2 + rng.normal(0.0, 0.05, 10)
    runs = _paired_runs(
        {1: (luck + gain, luck), 2: (luck + 0.2 * np.sign(np.arange(10) % 2 - 0.5), luck)}, 10
    )
    _, low_a, high_a, _ = common.t_interval(luck + gain)
    _, low_b, high_b, _ = common.t_interval(luck)
    assert low_a < high_b and low_b < high_a  # the unpaired intervals overlap
    c = common.compare(runs, "v", "explorer", "random")
    assert list(c.table.verdict) == [common.ABOVE, common.UNRESOLVED]  # +-0.2 alternating: mean 0
    # Shuffling the seeds of one side breaks the pairs: no longer resolved.
    shuffled = runs.copy()
    mine = (shuffled.strategy == "random") & (shuffled.foragers == 1)
    shuffled.loc[mine, "seed"] = rng.permutation(shuffled.loc[mine, "seed"].to_numpy())
    assert common.compare(shuffled, "v", "explorer", "random").table.verdict.iloc[0] == (
        common.UNRESOLVED
    )


def test_compare_over_another_column_with_missing_seeds_and_groups():
    runs = pd.DataFrame(
        {
            "sharing": ["none"] * 6 + ["patches"] * 6,
            "foragers": [1, 1, 1, 2, 2, 2] * 2,
            "strategy": "explorer",
            "seed": [0, 1, 2] * 4,
            "v": [1.0, 2.0, 3.0, 1.5, 2.5, 3.4, 1.2, 2.3, 3.1, 1.4, np.nan, 3.6],
        }
    )
    c = common.compare(runs, "v", 2, 1, column="foragers", by=("sharing",))
    assert list(c.table.sharing) == ["none", "patches"]
    assert list(c.table.n) == [3, 2]  # the NaN drops one pair
    assert c.table["diff"].iloc[0] == pytest.approx((0.5 + 0.5 + 0.4) / 3)
    assert c.table.verdict.iloc[0] == common.ABOVE
    # A seed missing on one side is left out of the pairs.
    fewer = runs.drop(index=[0])
    assert common.compare(fewer, "v", 2, 1, column="foragers", by=("sharing",)).table.n.iloc[0] == 2
    with pytest.raises(ValueError, match="two runs"):
        common.compare(pd.concat([runs, runs]), "v", 2, 1, column="foragers", by=("sharing",))
    with pytest.raises(ValueError, match="no column 'nope'"):
        common.compare(runs, "nope", 2, 1, column="foragers")
    two = common.compare(runs, "v", 2, 1, column="foragers", by=("sharing", "strategy"))
    assert two.sentence(over="strategies").startswith("sharing none: 2 above 1 at 1 of 1")
    # Sharing modes and strategies come in their usual order, not the alphabet's.
    modes = runs.assign(sharing=runs.sharing.map({"none": "patches", "patches": "maps"}))
    order = common.compare(modes, "v", 2, 1, column="foragers", by=("sharing",)).table.sharing
    assert list(order) == ["patches", "maps"]
    # A clause with nothing resolved still names what was compared.
    flat = common.compare(runs.assign(v=1.0), "v", 2, 1, column="foragers", by=("sharing",))
    assert flat.sentence().startswith("2 against 1 not resolved at none, patches (")


def test_seeds_needed_is_the_smallest_sample_that_resolves():
    rng = np.random.default_rng(5)
    diff = rng.normal(0.0, 1.0, 6)
    diff = (diff - diff.mean()) / diff.std(ddof=1) * 1.0 + 0.5  # mean 0.5, sd 1 exactly
    runs = _paired_runs({1: (diff, np.zeros(6))}, 6)
    c = common.compare(runs, "v", "explorer", "random")
    assert c.table.verdict.iloc[0] == common.UNRESOLVED
    k = int(common.seeds_needed(c).iloc[0])

    def resolves(n):
        return stats.t.ppf(0.975, n - 1) * 1.0 / np.sqrt(n) < 0.5

    assert resolves(k) and not resolves(k - 1)
    assert 17 <= k <= 19  # (1.96 sd / d)^2 = 15.4, a little more for t
    same = _paired_runs({1: (np.ones(4), np.ones(4))}, 4)
    assert (
        common.seeds_needed(common.compare(same, "v", "explorer", "random"), cap=50).iloc[0] == 50
    )


def test_fmt_and_estimate():
    assert common.fmt(0.0123456) == "0.0123"
    assert common.fmt(1234.5) == "1234"
    assert common.fmt(1.0) == "1.00"
    assert common.fmt(float("nan")) == "n/a"
    assert common.estimate(0.5, 0.25, 0.75, 5) == "0.500 (95 % CI 0.250 to 0.750, 5 seeds)"
    assert common.estimate(1.0017, 1.0, 1.01, 2, "terrains", digits=4, extra="; x") == (
        "1.002 (95 % CI 1.000 to 1.010, 2 terrains; x)"
    )
    assert common.estimate(2.0, 2.0, 2.0, 1) == "2.00 (1 seed: no interval)"


def test_findings_are_written_as_the_readme_bullets_and_a_csv(tmp_path):
    runs = _paired_runs({1: (np.arange(4.0) + 1, np.arange(4.0)), 2: (np.ones(4), np.ones(4))}, 4)
    c = common.compare(runs, "v", "explorer", "random")
    second = common.Findings("exploration", "small")
    second.add("ratio", "the way out is longer")
    second.write(tmp_path)
    first = common.Findings("foraging_efficiency", "small")
    shown = first.add("efficiency", c.sentence(), rows=c.rows())
    assert "explorer above random at 1 of 2" in shown.data
    with pytest.raises(ValueError, match="twice"):
        first.add("efficiency", "again")
    path = first.write(tmp_path)
    text = path.read_text(encoding="utf-8").splitlines()
    assert text[0].startswith("<!--") and "foraging_efficiency: small" in text[0]
    # The foraging part comes first although written last; one bullet per finding.
    assert text[1:] == [f"- {c.sentence()}", "- the way out is longer"]
    table = pd.read_csv(tmp_path / "findings.csv")
    assert list(table.finding) == ["efficiency", "efficiency"]
    assert list(table.verdict) == [common.ABOVE, common.UNRESOLVED]
    assert list(table.n) == [4, 4] and set(table.part) == {"foraging_efficiency"}
    with pytest.raises(ValueError, match="part"):
        common.Findings("nope", "small")


# ---------------------------------------------------------------------- the kernel


def test_runs_this_python():
    major, minor = sys.version_info[:2]
    for argv0 in ("python", f"python{major}", f"python{major}.{minor}", sys.executable):
        assert runner.runs_this_python([argv0, "-m", "ipykernel_launcher"])
    assert not runner.runs_this_python(["/nonexistent/bin/python", "-m", "ipykernel_launcher"])
    assert not runner.runs_this_python([])


def _kernel_python() -> str:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import sys\nsys.executable")])
    runner.execute_notebook(nb, timeout=60)
    return nb.cells[0].outputs[0]["data"]["text/plain"].strip("'\"")


@pytest.mark.slow
def test_the_kernel_is_this_python():
    assert _kernel_python() == sys.executable


@pytest.mark.slow
def test_a_kernelspec_of_another_python_is_replaced_by_this_one(monkeypatch):
    monkeypatch.setattr(runner, "runs_this_python", lambda argv: False)
    assert _kernel_python() == sys.executable


# ---------------------------------------------------------------------- executed at small size


@pytest.mark.slow
@pytest.mark.parametrize("name", runner.NOTEBOOKS)
def test_each_notebook_runs_at_small_size_and_draws_its_figures(tmp_path, name):
    out = tmp_path / "analysis"
    assert runner.main(["--size", "small", "--out", str(out), "--only", name]) == 0
    html = (out / f"{name}.html").read_text(encoding="utf-8")
    # Every figure is shown in the HTML too, and no cell failed.
    assert html.count("data:image/png;base64") >= len(FIGURES[name])
    assert "Traceback" not in html
    for figure in FIGURES[name]:
        path = out / f"{figure}.png"
        assert path.is_file(), f"{figure}.png was not written"
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 200 and image.shape[1] > 400
        ink = np.abs(image[..., :3] - 1.0).max(axis=-1) > 0.1
        assert ink.mean() > 0.02, f"{figure}.png is blank"
        assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50
        for colour in COLOURS[figure]:
            assert _pixels_near(image, colour) >= 20, f"{figure}.png shows no {colour}"
    # The findings, computed: one bullet each, every number with its sample size.
    findings = (out / "findings.md").read_text(encoding="utf-8").splitlines()
    assert findings[0].startswith("<!--") and f"{name}: small" in findings[0]
    assert len(findings) >= 3 and all(line.startswith("- ") for line in findings[1:])
    table = pd.read_csv(out / "findings.csv")
    assert set(table.part) == {name} and (table["size"] == "small").all()
    if name == "foraging_efficiency":
        text = "\n".join(findings)
        for other in ("random", "bug2", "omniscient"):
            assert f"explorer against {other}" in text or f"explorer above {other}" in text
        assert "3 seeds" in text  # the focused experiment at small size
        assert set(table.verdict.dropna()) <= {common.ABOVE, common.BELOW, common.UNRESOLVED}
        focus = pd.read_csv(out / "foraging_focus_runs.csv")
        assert len(focus) == 3 * 2 * 3 * 3  # strategies x sharing x sizes x seeds
        runs = pd.read_csv(out / "foraging_runs.csv")
        # The small sweep still covers every strategy and sharing mode, over 3 sizes x 2 seeds.
        assert len(runs) == 4 * 3 * 3 * 2
        assert set(runs.strategy) == {"explorer", "random", "bug2", "omniscient"}
        assert set(runs.sharing) == {"none", "patches", "maps"}
        assert (runs.steps <= 100).all() and (runs.food_delivered >= 0).all()
        trips = pd.read_csv(out / "foraging_trips.csv")
        assert len(trips) > 0 and (trips.return_ratio >= 1 - 1e-9).all()
    else:
        trips = pd.read_csv(out / "exploration_trips.csv")
        assert len(trips) == 3 * 1 * 2
        assert trips.reached.all() and trips.home.all()
        assert (trips.out_ratio >= 1 - 1e-9).all() and (trips.return_ratio >= 1 - 1e-9).all()
        assert np.allclose(trips.back, trips.known)  # the way home is the known optimum


def test_notebooks_are_found_beside_the_runner():
    for name in runner.NOTEBOOKS:
        assert Path(runner.notebook_path(name)).is_file()

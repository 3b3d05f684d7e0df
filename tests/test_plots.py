"""Figures that explain themselves (bha.experiments.plots), checked through matplotlib's objects: every PNG
the main job writes has a title naming the plant, the learner and the run, labelled axes with plain tick
labels, a legend wherever a panel shows more than one series, and colour-blind-safe colours."""

from __future__ import annotations

import numpy as np
import pytest

from bha.experiments import plots as P
from conftest import RUN_ID
from figure_checks import describe, problems


def test_every_png_of_the_main_job_is_a_figure_that_explains_itself(main_job):
    folder = main_job["folder"]
    assert main_job["rc"] == 0 and main_job["stray"] == []  # no figure saved around bha.experiments.engine.results.save_figure
    pngs = {str(p) for p in folder.rglob("*.png")}
    described = {f["file"]: f for f in main_job["figures"]}
    assert pngs and pngs <= set(described), f"PNGs not drawn as checked figures: {sorted(pngs - set(described))}"
    bad = {f: problems(described[f], must_name=("twin", "learner", RUN_ID)) for f in sorted(pngs)}
    assert not any(bad.values()), {f: p for f, p in bad.items() if p}
    # what the checks looked at: stills are images on cm axes, the learning curves have their legends
    names = {f.rsplit("/", 1)[-1]: d for f, d in described.items()}
    assert names["grid.png"]["axes"][0]["images"] == 1 and names["grid.png"]["axes"][0]["xlabel"] == "x1 [cm]"
    assert all(ax["legend"] for ax in names["fig5_curves.png"]["axes"])  # (b) and (c) too


def test_the_checks_catch_a_figure_drawn_with_matplotlibs_defaults():
    plt = P.pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 9000, 18000], [30.0, 3.0, 2.0], color="tab:red")
    ax.plot([0, 9000, 18000], [31.0, 4.0, 2.5], color="tab:green")
    ax.set_yscale("log")
    found = problems(describe(fig))
    plt.close(fig)
    assert "no title" in found
    assert any("no xlabel" in p for p in found) and any("no ylabel" in p for p in found)
    assert any("is not a plain number" in p and "10^" in p for p in found)  # log ticks as powers of ten
    assert any("2 series and no legend" in p for p in found)
    assert any("not colour-blind safe" in p for p in found)


def test_a_figure_drawn_with_the_plot_module_passes_the_same_checks():
    fig, axes = P.figure(2, title=P.run_title("Curves", "cc", "a learner", "here/it"), sharey=True)
    for k, ax in enumerate(axes[0]):
        P.curve(ax, [0, 9000, 18000], [30.0, 3.0, 2.0 + k], label="mean", color=P.colour(0))
        P.band(ax, [0, 9000, 18000], [30.0, 3.0, 2.0], [1.0, 0.5, 0.2], n=5, color=P.colour(0))
        P.reference(ax, 1.93, "paper: 1.93 cm")
        P.samples_axis(ax)
        P.error_axis(ax)
        P.legend(ax)
    desc = describe(fig)
    P.pyplot().close(fig)
    assert problems(desc, must_name=("CC plant", "a learner", "here/it")) == []
    assert "\u00b1 1 std over 5 seeds" in desc["axes"][0]["legend"]


@pytest.mark.parametrize("x, joined", [
    ([0, 600], []),  # a run shorter than its evaluation interval: t = 0 and T, nothing measured between
    ([0, 9000, 18000, 27000], [(0, 4)]),
    ([0, 9000, 18000, 30000, 36000], [(0, 5)]),  # an extra evaluation (--eval-at) is no gap
    ([0, 1000, 2000, 20000, 21000, 22000], [(0, 3), (3, 6)]),  # a gap: no line across it
])
def test_lines_join_only_evaluations_without_a_gap(x, joined):
    assert [(s.start, s.stop) for s in P.runs(x) if s.stop - s.start > 1] == joined
    plt = P.pyplot()
    fig, ax = plt.subplots()
    P.curve(ax, x, np.ones(len(x)), label="c", color=P.BLUE)
    with_data = [line for line in ax.get_lines() if len(line.get_xdata())]
    assert len(with_data[0].get_xdata()) == len(x) and with_data[0].get_linestyle() == "None"  # a marker at every evaluation
    assert [len(line.get_xdata()) for line in with_data[1:]] == [b - a for a, b in joined]
    plt.close(fig)


def test_tick_labels_are_plain_numbers():
    assert [P.plain(v) for v in (0.3, 2.0, 30.0, 20000.0, 1500.0, 0.0)] == ["0.3", "2", "30", "20\u2009000", "1\u2009500", "0"]


def test_a_plants_subfolder_is_named_by_its_run(tmp_path):
    run = tmp_path / "sec2" / "r1"
    (run / "cc").mkdir(parents=True)
    (run / "twin").mkdir()
    (run / "config.json").write_text("{}")
    (run / "twin" / "config.json").write_text("{}")  # a run of its own inside the run (the main job's babble trial)
    assert [P.run_name(run / s) for s in ("", "cc", "twin")] == ["sec2/r1", "sec2/r1", "r1/twin"]


@pytest.fixture
def drawn(monkeypatch):
    """The figures a plot function hands to plots.save, described (tests/figure_checks.py) instead of written."""
    seen = []

    def record(fig, out, name):
        seen.append((name, describe(fig)))
        P.pyplot().close(fig)
        return name

    monkeypatch.setattr(P, "save", record)
    return seen


def test_the_validation_figures_explain_themselves(drawn, tmp_path):
    """Table I after, the Morris screening and the closed-loop rest, from made-up results (their runs take
    minutes): each passes the checks the main job's figures pass."""
    from bha.experiments import validation_plots
    from bha.experiments.table1_after import plot_table1_after
    from bha.experiments.uncertainty import plot_indices

    rng = np.random.default_rng(0)
    table = {k: (0.2 + 0.02 * rng.random((5, 3))).tolist() for k in ("twin_before", "predicted", "paper_before", "paper")}
    change = {k: (0.004 * rng.standard_normal((5, 3))).tolist() for k in ("predicted_change_m", "paper_change_m")}
    plot_table1_after({"samples": 90000, "max_error_m": 0.0031, "rows": ["000", "100", "110", "111", "010"], **table, **change}, tmp_path)
    outputs = {f"out{j}": {"nominal": 1.0, "p05": 0.8, "p95": 1.3,
                           "indices": {f"group.p{i}": {"total": 0.1 * i + 0.01 * j, "first": 0.05 * i} for i in range(10)}} for j in range(5)}
    plot_indices({"outputs": outputs, "parameters": [{}] * 10}, tmp_path)
    t = np.arange(10) * 0.2 + 60.0
    validation_plots.rest(t, [rng.random((10, 3)) * 1e-4 for _ in range(2)], [0.1, 0.2], tmp_path, noise=True)
    assert [n for n, _ in drawn] == ["twin_table1_after.png", "twin_uncertainty.png", "twin_rest_noise.png"]
    bad = {n: problems(d, must_name=("twin",)) for n, d in drawn}
    assert not any(bad.values()), bad
    assert "\u00b1 2.5 and \u00b1 5 mm" in drawn[0][1]["axes"][1]["legend"]
    assert len(drawn[1][1]["axes"]) == 5 and all(ax["xlabel"] == "index from Morris \u03bc, \u03c3" for ax in drawn[1][1]["axes"])  # the empty 6th-8th panels removed

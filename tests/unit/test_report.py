"""Figures and counts of the report, on small synthetic tables."""

from __future__ import annotations

import colorsys

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from graspqm import report as rp
from graspqm import summary as rs
from graspqm.errors import InputError
from graspqm.stages import report as stage

HANDS = ("barrett", "sdh")
OBJECTS = ("bottle", "lemon")


def assert_not_blank(path, min_colours: int = 20) -> np.ndarray:
    """The file exists, its pixels vary and it has more than a few distinct colours."""
    assert path.is_file(), path
    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.std() > 5, f"{path} is (nearly) uniform"
    packed = (img[..., 0].astype(np.int32) << 16) | (img[..., 1].astype(np.int32) << 8) | img[..., 2]
    n = len(np.unique(packed))
    assert n > min_colours, f"{path} has only {n} colours"
    return img


def make_tables(n_grasps: int = 6, n_trials: int = 3) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(executions, dataset) with outcomes fixed by the grasp index: every count is known.

    Grasp g of each (hand, object): g % 3 == 0 all stable (robust), g % 3 == 1 mixed
    (trial 0 unstable: fragile), g % 3 == 2 all unstable (futile); trial 2 of every
    fourth grasp (g % 4 == 3) is excluded (approach_collision).
    """
    rng = np.random.default_rng(1)
    ex, ds = [], []
    for hand in HANDS:
        for obj in OBJECTS:
            for g in range(n_grasps):
                gid = f"{hand}:{obj}:{g:05d}"
                feats = rng.uniform(size=7)
                outs = []
                for t in range(n_trials):
                    if g % 4 == 3 and t == 2:
                        o, fm = "excluded", "approach_collision"
                    elif g % 3 == 0 or (g % 3 == 1 and t > 0):
                        o, fm = "stable", ""
                    else:
                        o, fm = "unstable", "slipped_during_lift"
                    outs.append(o)
                    ex.append(dict(grasp_id=gid, hand=hand, object=obj, trial=t, stable_pose=0,
                                   weight_variant="standard", outcome=o, failure_mode=fm))
                cat = ("robust", "fragile", "futile")[g % 3]
                for t, o in enumerate(outs):
                    if o != "excluded":
                        ds.append(dict(grasp_id=gid, hand=hand, object=obj, trial=t, stable_pose=0,
                                       weight_variant="standard", binary=o, category=cat,
                                       **dict(zip(rp.SEVEN_NORM, feats))))
    return pd.DataFrame(ex), pd.DataFrame(ds)


@pytest.fixture(scope="module")
def tables():
    return make_tables()


def correlation(ds: pd.DataFrame) -> pd.DataFrame:
    c = ds[list(rp.SEVEN_NORM)].corr("spearman")
    names = list(rp.SEVEN)
    c.index, c.columns = names, names
    return c


def paper_table(group: str, groups, schemes) -> pd.DataFrame:
    rows = []
    for s in schemes:
        for k, name in enumerate(groups):
            rows.append({group: name, "label_scheme": s, "cv_mean": 0.6 + 0.03 * k, "cv_std": 0.04,
                         "test_accuracy": 0.55 + 0.02 * k, "paper_train": 0.7, "paper_train_std": 0.05,
                         "paper_test": 0.68})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ figures


def write_inputs(ex: pd.DataFrame, ds: pd.DataFrame, res) -> dict[str, list]:
    """The stages' files under ``res`` (results/), laid out as the workflow writes them."""
    inputs = {k: [] for k in ("datasets", "correlations", "executions", "confusions", "table1", "table2",
                              "candidates_summaries")}
    cs = candidate_summaries()
    for hand in HANDS:
        p = res / "datasets" / f"{hand}.parquet"
        p.parent.mkdir(parents=True, exist_ok=True)
        ds[ds["hand"] == hand].to_parquet(p)
        inputs["datasets"].append(p)
        p = res / hand / "metric_correlation.parquet"
        p.parent.mkdir(parents=True, exist_ok=True)
        correlation(ds[ds["hand"] == hand]).to_parquet(p)
        inputs["correlations"].append(p)
        for obj in OBJECTS:
            d = res / hand / obj
            d.mkdir(parents=True, exist_ok=True)
            ex[(ex["hand"] == hand) & (ex["object"] == obj)].to_parquet(d / "executions.parquet")
            inputs["executions"].append(d / "executions.parquet")
            sub = cs[(cs["hand"] == hand) & (cs["object"] == obj)][["reason", "count"]]  # no hand/object columns
            sub.to_parquet(d / "candidates_summary.parquet")
            inputs["candidates_summaries"].append(d / "candidates_summary.parquet")
    cats = list(rp.CATEGORIES)
    for scheme, labels in (("category3", cats), ("binary", ["stable", "unstable"])):
        p = res / "models" / "both" / scheme / "seven" / "tree" / "confusion.csv"
        p.parent.mkdir(parents=True)
        n = len(labels)
        pd.DataFrame(np.eye(n, dtype=int) * 8 + 1, index=pd.Index(labels, name="true"), columns=labels).to_csv(p)
        inputs["confusions"].append(p)
    t2 = paper_table("classifier", ["knn", "tree", "random_forest"], ["binary", "category3"])
    t2.loc[t2["classifier"] == "random_forest", ["paper_train", "paper_train_std", "paper_test"]] = np.nan
    for name, table in (("table1", paper_table("metric", rp.SEVEN, ["category3", "robust_vs_futile"])),
                        ("table2", t2)):
        p = res / "tables" / f"{name}.csv"
        p.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(p, index=False)
        inputs[name].append(p)
    return inputs


@pytest.fixture(scope="module")
def built(tables, tmp_path_factory):
    """Every output of :func:`graspqm.stages.report.run_plot_figures`, made once from files."""
    ex, ds = tables
    res = tmp_path_factory.mktemp("report") / "results"
    inputs = write_inputs(ex, ds, res)
    outputs = {k: res / "figures" / f"{k}.png" for k in stage.FIGURES if not k.startswith("run_summary")}
    outputs["run_summary_csv"] = res / "tables" / "run_summary.csv"
    outputs["run_summary_md"] = res / "tables" / "run_summary.md"
    outputs["run_summary_html"] = res / "tables" / "run_summary.html"
    return inputs, outputs, stage.run_plot_figures(inputs, outputs)


@pytest.mark.parametrize("name", [k for k in stage.FIGURES if not k.startswith("run_summary")])
def test_every_figure_is_written_and_not_blank(built, name):
    _, outputs, done = built
    assert done[name] == outputs[name]
    assert_not_blank(outputs[name])


def test_plot_figures_reads_hand_and_object_from_the_paths(built):
    inputs, outputs, _ = built
    summary = pd.read_csv(outputs["run_summary_csv"])
    hit = summary[(summary["section"] == "candidates") & (summary["scope"] == "sdh/lemon")
                  & (summary["item"] == "rejected: no_contact")]
    assert hit["count"].tolist() == [12]
    assert stage._confusion_title(inputs["confusions"][0]) == "both/category3/seven/tree"
    assert outputs["run_summary_md"].read_text().startswith("# Run summary")
    page = outputs["run_summary_html"].read_text()
    assert page.count("<table") == 4 and "rejected: no_contact" in page


def test_plot_figures_script_passes_named_inputs_and_outputs(built, tmp_path):
    import runpy
    from pathlib import Path

    from snakemake.iocontainers import Namedlist

    inputs, _, _ = built
    sm = type("Snakemake", (), {})()
    sm.input = Namedlist(fromdict={k: [str(p) for p in v] for k, v in inputs.items()})
    sm.output = Namedlist(fromdict={"label_counts": str(tmp_path / "l.png"), "run_summary_md": str(tmp_path / "s.md")})
    sm.log = Namedlist([str(tmp_path / "log.txt")])
    script = Path(__file__).resolve().parents[2] / "workflow" / "scripts" / "plot_figures.py"
    runpy.run_path(str(script), init_globals={"snakemake": sm})
    assert_not_blank(tmp_path / "l.png")
    assert "| all | 72 | 36 | 32 | 4 |" in (tmp_path / "s.md").read_text()
    assert "Run summary" in (tmp_path / "log.txt").read_text()  # the counts go to the log too


def test_plot_figures_names_a_missing_input(tmp_path):
    with pytest.raises(InputError, match="needs input"):
        stage.run_plot_figures({}, {"label_counts": tmp_path / "l.png"})
    with pytest.raises(InputError, match="unknown output"):
        stage.run_plot_figures({}, {"pie_chart": tmp_path / "p.png"})


def test_metric_distributions_survive_constant_and_missing_categories(tmp_path):
    _, ds = make_tables()
    ds = ds[(ds["category"] != "fragile") & (ds["hand"] == "barrett")].copy()
    ds["Q_B1_norm"] = 0.5  # zero spread: no violin can be drawn, the median still is
    assert_not_blank(rp.plot_metric_distributions(ds, tmp_path / "d.png", metrics=("Q_A1_norm", "Q_B1_norm")))


def test_correlation_rejects_mismatched_names(tables, tmp_path):
    _, ds = tables
    c = correlation(ds)
    c.columns = [f"x{i}" for i in range(7)]
    with pytest.raises(InputError, match="not square"):
        rp.plot_correlation({"barrett": c}, tmp_path / "c.png")


def test_failure_mode_figure_without_exclusions_still_draws(tables, tmp_path):
    ex, _ = tables
    assert_not_blank(rp.plot_failure_modes(ex[ex["outcome"] != "excluded"], tmp_path / "f.png"))


def test_paper_comparison_draws_the_tables_module_output(tmp_path):
    from graspqm import tables

    rows = []
    for scheme in ("binary", "category3"):
        for split in ("grouped", "random"):
            for k, clf in enumerate(("knn", "tree")):
                rows.append(dict(table="table2", dataset="both", label_scheme=scheme, feature_set="seven",
                                 classifier=clf, split=split, cv_mean=0.6 + 0.05 * k, cv_std=0.03,
                                 test_accuracy=0.58 + 0.04 * k, baseline_accuracy=0.5, balanced_accuracy=0.55,
                                 macro_f1=0.5, n_train=80, n_test=20))
    t2 = tables.table2(pd.DataFrame(rows))
    assert_not_blank(rp.plot_paper_comparison(t2, tmp_path / "t2.png"))


def test_paper_comparison_names_the_missing_column(tmp_path):
    t = paper_table("metric", rp.SEVEN, ["category3"]).drop(columns="paper_test")
    with pytest.raises(InputError, match="paper_test"):
        rp.plot_paper_comparison(t, tmp_path / "t.png")
    t = paper_table("metric", rp.SEVEN, ["category3"]).rename(columns={"metric": "what"})
    with pytest.raises(InputError, match="metric or classifier"):
        rp.plot_paper_comparison(t, tmp_path / "t.png")


def test_paper_comparison_refuses_two_rows_for_one_bar(tmp_path):
    t = paper_table("metric", rp.SEVEN, ["category3"])
    with pytest.raises(InputError, match="several rows"):
        rp.plot_paper_comparison(pd.concat([t, t.iloc[:1]]), tmp_path / "t.png")


def test_success_rates_count_only_voting_executions(tables):
    ex, _ = tables
    r = rp.success_rates(ex).set_index(["hand", "object"]).loc[("barrett", "bottle")]
    # 6 grasps x 3 trials; grasp 3 trial 2 excluded; stable: g0 x3, g1 x2, g3 x2 (trial 2 excluded), g4 x2
    assert (r["stable"], r["unstable"], r["excluded"], r["voting"]) == (9, 8, 1, 17)
    assert r["success_rate"] == pytest.approx(9 / 17)
    assert r["lower"] < 9 / 17 < r["upper"]


def test_wilson_interval_contains_the_rate_at_none_and_all():
    # rounding once put the lower bound of 0 of 1,093 a hair above 0, and the success-rate
    # figure refused the negative error bar
    k = np.array([0, 0, 0, 6, 21, 3])  # 0 of 11 and all of 6 or 21 are cases the rounding caught
    n = np.array([1, 11, 22, 6, 21, 9])
    lo, hi = rp.wilson_interval(k, n)
    p = k / n
    assert np.all((lo <= p) & (p <= hi) & (lo >= 0) & (hi <= 1))
    assert np.all(lo[:3] == 0.0) and np.all(hi[3:5] == 1.0)


def test_wilson_interval_matches_the_closed_form():
    lo, hi = rp.wilson_interval(np.array([5]), np.array([10]))
    assert lo[0] == pytest.approx(0.2366, abs=1e-4) and hi[0] == pytest.approx(0.7634, abs=1e-4)
    lo, hi = rp.wilson_interval(np.array([0]), np.array([0]))
    assert np.isnan(lo[0]) and np.isnan(hi[0])


def test_category_colours_are_green_amber_red():
    hue = {c: colorsys.rgb_to_hsv(*(v / 255 for v in rp.hex_to_rgb(rp.CATEGORY_COLOURS[c])))[0] * 360
           for c in rp.CATEGORIES}
    assert 90 < hue["robust"] < 150
    assert 30 < hue["fragile"] < 50
    assert hue["futile"] < 10 or hue["futile"] > 350


def test_figure_is_written_atomically_with_the_suffix_format(tables, tmp_path):
    _, ds = tables
    out = rp.plot_label_counts(ds, tmp_path / "l.pdf")
    assert out.read_bytes()[:4] == b"%PDF"
    assert [p.name for p in tmp_path.iterdir()] == ["l.pdf"]  # no temporary file left


# ------------------------------------------------------------------ counts


def candidate_summaries() -> pd.DataFrame:
    rows = []
    for i, hand in enumerate(HANDS):
        for j, obj in enumerate(OBJECTS):
            rows += [dict(hand=hand, object=obj, reason="accepted", count=6),
                     dict(hand=hand, object=obj, reason="no_contact", count=10 + i + j),
                     dict(hand=hand, object=obj, reason="palm_collision", count=3)]
    return pd.DataFrame(rows)


def test_run_summary_counts_match_the_inputs_exactly(tables):
    ex, ds = tables
    s = rs.run_summary(candidate_summaries(), ex, {"barrett": ds[ds["hand"] == "barrett"], "both": ds})
    # candidates: 6 accepted + (10 + i + j) + 3 rejected per pair
    assert s.count("candidates", "sdh/lemon", "sampled") == 6 + 12 + 3
    assert s.count("candidates", "sdh/lemon", "rejected: no_contact") == 12
    assert s.count("candidates", "barrett", "rejected") == (10 + 3) + (11 + 3)
    assert s.count("candidates", "all", "accepted") == 24
    assert s.count("candidates", "all", "sampled") == 24 + (10 + 11 + 11 + 12) + 4 * 3
    # executions: per pair 18 = 9 stable + 8 unstable + 1 excluded (see the success-rate test)
    assert s.count("executions", "barrett/bottle", "total") == 18
    assert s.count("executions", "all", "stable") == 4 * 9
    assert s.count("executions", "all", "unstable") == 4 * 8
    assert s.count("executions", "sdh", "excluded") == 2
    assert s.count("failure_modes", "all", "excluded: approach_collision") == 4
    assert s.count("failure_modes", "all", "unstable: slipped_during_lift") == 32
    # datasets: 17 voting rows per pair, 6 candidates per pair
    assert s.count("datasets", "both", "rows") == 4 * 17
    assert s.count("datasets", "both", "candidates") == 24
    assert s.count("datasets", "barrett", "rows") == 34
    assert s.count("datasets", "barrett", "hands") == 1
    assert s.count("datasets", "both", "objects") == 2
    assert s.count("datasets", "both", "robust") == 4 * 5  # g0 and g3 x 3 trials minus g3's excluded one
    assert s.count("datasets", "both", "robust") + s.count("datasets", "both", "fragile") + \
        s.count("datasets", "both", "futile") == 4 * 17
    assert s.count("datasets", "both", "stable") == 36


def test_run_summary_uses_a_given_sampled_count():
    cs = pd.DataFrame([dict(hand="h", object="o", reason="sampled", count=100),
                       dict(hand="h", object="o", reason="accepted", count=40),
                       dict(hand="h", object="o", reason="no_contact", count=60)])
    s = rs.run_summary(cs, None, None)
    assert s.count("candidates", "h/o", "sampled") == 100
    assert s.count("candidates", "h/o", "rejected") == 60


def test_run_summary_markdown_and_csv_round_trip(tables, tmp_path):
    ex, ds = tables
    s = rs.run_summary(candidate_summaries(), ex, {"both": ds})
    rs.write_run_summary(s, tmp_path / "s.csv", tmp_path / "s.md")
    back = pd.read_csv(tmp_path / "s.csv")
    pd.testing.assert_frame_equal(back, s.table.reset_index(drop=True), check_dtype=False)
    md = (tmp_path / "s.md").read_text()
    assert "| all | 72 | 36 | 32 | 4 |" in md  # executions: total, stable, unstable, excluded
    assert "## Dataset sizes" in md


def test_run_summary_rejects_an_unknown_outcome(tables):
    ex, _ = tables
    bad = ex.assign(outcome=ex["outcome"].replace("excluded", "crashed"))
    with pytest.raises(InputError, match="crashed"):
        rs.run_summary(None, bad, None)


def test_the_report_and_the_renders_share_one_palette():
    # graspqm.report takes its palette from graspqm.palette
    from graspqm import palette

    assert rp.CATEGORY_COLOURS == palette.CATEGORY_COLOURS
    assert (rp.OURS_COLOURS, rp.PAPER_COLOURS, rp.HAND_COLOURS) == (
        palette.OURS_COLOURS, palette.PAPER_COLOURS, palette.HAND_COLOURS)
    for c in palette.CATEGORY_COLOURS.values():
        assert rp.hex_to_rgb(c) == palette.hex_to_rgb(c)

"""The run summary: candidates sampled and rejected by reason, executions by outcome and failure mode,
dataset sizes (``results/tables/run_summary.{csv,md,html}``)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import InputError
from .io import atomic_path, write_text
from .labels import BINARY, CATEGORIES, OUTCOMES
from .report import MODE_ORDER, require
from .tables import markdown_table, to_html_page


@dataclass
class RunSummary:
    """Counts of a whole run.

    Attributes
    ----------
    table : DataFrame
        Long form: ``section, scope, item, count``. ``section`` is ``candidates``
        (items: ``sampled``, ``accepted``, ``rejected``, then ``rejected: <reason>``),
        ``executions`` (``total`` and one item per outcome), ``failure_modes``
        (``<outcome>: <failure mode>``) or ``datasets`` (``rows``, ``candidates``,
        ``hands``, ``objects``, rows per category and per binary label).
        ``scope`` is ``hand/object``, ``hand`` (the hand's total), ``all``, or a
        dataset's name.
    """

    table: pd.DataFrame

    def section(self, name: str) -> pd.DataFrame:
        """One section as a wide table: a row per scope, a column per item (order kept)."""
        t = self.table[self.table["section"] == name]
        items = list(dict.fromkeys(t["item"]))
        scopes = list(dict.fromkeys(t["scope"]))
        return t.pivot(index="scope", columns="item", values="count").reindex(index=scopes, columns=items) \
            .fillna(0).astype(np.int64)

    def count(self, section: str, scope: str, item: str) -> int:
        t = self.table
        hit = t[(t["section"] == section) & (t["scope"] == scope) & (t["item"] == item)]
        return int(hit["count"].sum())

    def html(self) -> str:
        """The sections as HTML tables in one page (the report shows it)."""
        return to_html_page([(title, self.section(sec).reset_index() if (self.table["section"] == sec).any()
                              else pd.DataFrame()) for sec, title in _SECTION_TITLES.items()], "Run summary")

    def markdown(self) -> str:
        titles = {"candidates": "Candidates sampled and rejected by reason",
                  "executions": "Executions by outcome",
                  "failure_modes": "Executions by outcome and failure mode",
                  "datasets": "Dataset sizes (rows = non-excluded executions)"}
        out = ["# Run summary", ""]
        for sec, title in titles.items():
            out += [f"## {title}", ""]
            if (self.table["section"] == sec).any():
                out += [markdown_table(self.section(sec).reset_index()), ""]
            else:
                out += ["(none)", ""]
        return "\n".join(out)


_SECTION_TITLES = {"candidates": "Candidates sampled and rejected by reason",
                   "executions": "Executions by outcome",
                   "failure_modes": "Executions by outcome and failure mode",
                   "datasets": "Dataset sizes (rows = non-excluded executions)"}


def _rows(section: str, counts: pd.DataFrame, items: Sequence[str]) -> list[dict]:
    """Long rows from a wide table with ``hand``, ``object`` and item columns, with per-hand and overall totals."""
    rows = []
    for d in counts.to_dict("records"):
        for it in items:
            rows.append(dict(section=section, scope=f"{d['hand']}/{d['object']}", item=it, count=int(d[it])))
    for hand, g in counts.groupby("hand", sort=True):
        for it in items:
            rows.append(dict(section=section, scope=str(hand), item=it, count=int(g[it].sum())))
    for it in items:
        rows.append(dict(section=section, scope="all", item=it, count=int(counts[it].sum()) if len(counts) else 0))
    return rows


def run_summary(candidates: pd.DataFrame | None, executions: pd.DataFrame | None,
                datasets: Mapping[str, pd.DataFrame] | None) -> RunSummary:
    """Count the run: candidates sampled and rejected by reason, executions by outcome and failure mode, datasets.

    Parameters
    ----------
    candidates : DataFrame or None
        Candidate summaries of every hand x object: ``hand, object, reason, count``
        (reason ``accepted`` included; the sampled number is the sum over reasons,
        unless a reason ``sampled`` is given, which is then used as is).
    executions : DataFrame or None
        ``hand, object, outcome, failure_mode``, one row per execution.
    datasets : mapping of name -> DataFrame, or None
        Per-execution datasets (``grasp_id, hand, object, binary, category``).

    Returns
    -------
    RunSummary
    """
    rows: list[dict] = []
    if candidates is not None and len(candidates):
        require(candidates, ["hand", "object", "reason", "count"], "candidates_summary")
        c = candidates.groupby(["hand", "object", "reason"])["count"].sum().unstack(fill_value=0)
        if "attempts" in c and "sampled" not in c:  # the candidates stage calls the total "attempts"
            c = c.rename(columns={"attempts": "sampled"})
        reasons = [r for r in sorted(c.columns) if r not in ("accepted", "sampled")]
        wide = pd.DataFrame(index=c.index)
        wide["accepted"] = c["accepted"] if "accepted" in c else 0
        wide["rejected"] = c[reasons].sum(axis=1) if reasons else 0
        wide["sampled"] = c["sampled"] if "sampled" in c else wide["accepted"] + wide["rejected"]
        for r in reasons:
            wide[f"rejected: {r}"] = c[r]
        items = ["sampled", "accepted", "rejected"] + [f"rejected: {r}" for r in reasons]
        rows += _rows("candidates", wide.reset_index(), items)
    if executions is not None and len(executions):
        require(executions, ["hand", "object", "outcome"], "executions")
        o = (executions.groupby(["hand", "object"])["outcome"].value_counts().unstack(fill_value=0)
             .reindex(columns=list(OUTCOMES), fill_value=0))
        extra = sorted(set(executions["outcome"].unique()) - set(OUTCOMES))
        if extra:
            raise InputError("executions", f"outcome must be one of {list(OUTCOMES)}, got {extra}", key="outcome")
        o.insert(0, "total", o.sum(axis=1))
        rows += _rows("executions", o.reset_index(), ["total", *OUTCOMES])
        if "failure_mode" in executions.columns:
            fm = executions[executions["outcome"] != "stable"]
            fm = fm.assign(item=fm["outcome"].astype(str) + ": "
                           + fm["failure_mode"].fillna("").astype(str).replace("", "unspecified"))
            w = fm.groupby(["hand", "object"])["item"].value_counts().unstack(fill_value=0)
            if len(w):
                order = sorted(w.columns, key=lambda s: (OUTCOMES.index(s.split(": ")[0]) if s.split(": ")[0] in
                                                         OUTCOMES else 9, _mode_key(s.split(": ", 1)[1])))
                rows += _rows("failure_modes", w.reset_index(), order)
    for name, ds in (datasets or {}).items():
        require(ds, ["grasp_id", "hand", "object", "binary", "category"], f"dataset {name}")
        items = {"rows": len(ds), "candidates": ds["grasp_id"].nunique(), "hands": ds["hand"].nunique(),
                 "objects": ds[["hand", "object"]].drop_duplicates()["object"].nunique()}
        for cat in CATEGORIES:
            items[cat] = int((ds["category"] == cat).sum())
        for b in BINARY:
            items[b] = int((ds["binary"] == b).sum())
        rows += [dict(section="datasets", scope=str(name), item=k, count=int(v)) for k, v in items.items()]
    return RunSummary(pd.DataFrame(rows, columns=["section", "scope", "item", "count"]))


def _mode_key(mode: str) -> tuple[int, str]:
    return (MODE_ORDER.index(mode) if mode in MODE_ORDER else len(MODE_ORDER), mode)


def write_run_summary(summary: RunSummary, csv: str | os.PathLike | None = None,
                      md: str | os.PathLike | None = None, html: str | os.PathLike | None = None) -> None:
    """Write the long table as CSV and the sections as markdown and as HTML, atomically."""
    if csv is not None:
        with atomic_path(csv) as tmp:
            summary.table.to_csv(tmp, index=False)
    if md is not None:
        write_text(summary.markdown() + "\n", md)
    if html is not None:
        write_text(summary.html(), html)

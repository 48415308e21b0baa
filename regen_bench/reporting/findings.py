"""The findings table: which results of the thesis hold in these records, by a stated rule.

Pure functions over the seed summary (:func:`~regen_bench.reporting.tablebase.summarise_metrics`:
mean, sample std and count over refit seeds per configuration, table, classification and metric)
and the collected records (one row per cell, ``Results.records``):

- :func:`run_settings`: one row per run (data set and ``variant``, the rows of Tables 4.3/4.4)
  with its BIP setting read from the records' config: filter, library, anchored, profile;
- :func:`comparisons`: the comparisons of every finding (:data:`FINDINGS`) a run's records allow;
- :func:`findings_frame`: one tidy row per comparison: both quantities (names, cells, mean, std,
  n), the difference, the combined std and the verdict of :func:`decide`.

:mod:`regen_bench.reporting.findings_table` renders the frame (md/csv/tex). The verdict rule
(:data:`VERDICT_RULE`): with d = mean_A - mean_B and SE = sqrt(s_A^2/n_A + s_B^2/n_B),
|d| > 2 SE decides and the sign of d decides between "holds" and "contradicted"; below that,
"inconclusive"; fewer than two seeds on a side, "inconclusive (single run)". A baseline (hold
still, linear) is recorded once per data set and setting, so it is a constant: its term is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from regen_bench.reporting.baseline_rows import BASELINE_MODELS
from regen_bench.reporting.collect import MODEL_ORDER, SEGMENTATION_ORDER, config_key_columns
from regen_bench.reporting.tablebase import lookup_summary

__all__ = ["FINDINGS", "VERDICTS", "VERDICT_RULE", "Quantity", "Comparison", "combined_std",
           "decide", "run_settings", "comparisons", "findings_frame"]

#: finding id -> (short title, the claim as the thesis makes it, with where it makes it)
FINDINGS: dict[str, tuple[str, str]] = {
    "1": ("Segmenting improves BIP inference",
          "segmenting improves the inference of complex movements (thesis 5.1; 4.3: the BIP loss is "
          "lowest with segmenting and unencoded inputs; Table 4.4, optimal classification): BIP MSE "
          "of CL (Seg) and of CL (SegW) < CL (No Seg)"),
    "2": ("Encoding cuts BIP time",
          "encoding the inputs improved the temporal behaviour of the BIPs (thesis 5.1, 4.3; Table 4.4, "
          "optimal classification): avg. conditioning time of RWAE + CL < CL per segmentation, each at "
          "the number of DOFs its BIPs condition on (latent vs raw joints, shown)"),
    "3": ("MTL does not improve reconstruction",
          "the reconstruction MSE does not improve by incorporating MTL, nor is it significantly worse "
          "(thesis 4.3, Table 4.3): MSE of MTL RWAE > RWAE + CL per segmentation; 'inconclusive' "
          "here is no difference beyond the noise, as the thesis reports"),
    "4": ("No Seg MTL RWAE most accurate",
          "MTL RWAE without segmentation has the highest accuracy (thesis Table 4.3; 5.2: the "
          "segmented models are less accurate): its NN accuracy > the best other No Seg configuration"),
    "5": ("Latent BIPs: higher MSE",
          "BIPs on the RWAE encoding infer the controlled agent worse than BIPs on the raw joints "
          "(thesis 4.3: the RWAE does not encode time-dependent variations; 5.1; Table 4.4, optimal "
          "classification): BIP MSE of RWAE + CL > CL per segmentation"),
    "6a": ("Gated library beats single eBIP",
           "beyond the thesis: the gated library (one BIP per class, Algorithm 1) beats one "
           "multimodal BIP over all interactions (bip.library=single, no classifier): BIP MSE (NN "
           "classification) of the gated cell < the single-library cell, same model, No Seg, same "
           "data, profile and anchoring (same filter where recorded, else the EKF)"),
    "6b": ("EnKF beats EKF",
           "beyond the thesis: the ensemble BIP (bip.filter=enkf) infers the controlled agent better "
           "than the thesis's EKF: BIP MSE (optimal) of the EnKF cell < the EKF cell, same "
           "configuration, data, profile, library and anchoring"),
    "B1": ("BIP beats holding still",
           "baseline: the pipeline's BIP MSE (NN classification) < holding the start pose, per "
           "configuration"),
    "B2": ("Classifier beats linear baseline",
           "baseline: the NN accuracy > the causal logistic regression's (Table 4.3 baselines), per "
           "configuration"),
}
VERDICTS = ("holds", "contradicted", "inconclusive", "inconclusive (single run)", "not measured")
VERDICT_RULE = (
    "Verdict: with d = mean_A − mean_B and SE = sqrt(s_A^2/n_A + s_B^2/n_B) (s sample std, n seeds), "
    "|d| > 2 SE decides: 'holds' when d has the sign the finding predicts, 'contradicted' when it has "
    "the other; otherwise 'inconclusive'; 'inconclusive (single run)' when A or B has fewer than two "
    "seeds; a baseline (hold still, linear) is recorded once per data set and setting and counts as a "
    "constant (its term of SE is 0); 'not measured' when a cell failed or its records lack the metric.")


@dataclass(frozen=True)
class Quantity:
    """One compared number: a metric of one configuration of one run.

    ``baseline``: "hold" / "linear" when the number is that baseline's (read from the
    configuration's own cells, where the baselines stage writes it), a constant over seeds.
    """

    model: str
    segmentation: str
    table: str
    classification: str
    metric: str
    variant: str = ""
    baseline: str = ""

    def key(self, data: str) -> tuple[str, ...]:
        return (str(data), self.variant, self.model, self.segmentation, self.table,
                self.classification, self.metric)


@dataclass(frozen=True)
class Comparison:
    """Finding ``finding`` predicts A < B (``expected`` -1) or A > B (+1)."""

    finding: str
    a: Quantity
    b: Quantity
    expected: int


def combined_std(std_a: float, n_a: int, std_b: float, n_b: int, *, constant_a: bool = False,
                 constant_b: bool = False) -> float:
    """sqrt(s_a^2/n_a + s_b^2/n_b): the std of the difference of two means over seeds.

    A constant side contributes 0; NaN when a non-constant side has fewer than two seeds.
    """
    total = 0.0
    for std, n, constant in ((std_a, n_a, constant_a), (std_b, n_b, constant_b)):
        if constant:
            continue
        if n < 2 or not math.isfinite(std):
            return math.nan
        total += std * std / n
    return math.sqrt(total)


def decide(difference: float, se: float, n_a: int, n_b: int, expected: int, *,
           constant_a: bool = False, constant_b: bool = False) -> str:
    """The verdict of :data:`VERDICT_RULE` for d = ``difference`` and SE = ``se``."""
    if n_a < 1 or n_b < 1 or not math.isfinite(difference):
        return "not measured"
    if (n_a < 2 and not constant_a) or (n_b < 2 and not constant_b) or not math.isfinite(se):
        return "inconclusive (single run)"
    if abs(difference) > 2.0 * se:
        return "holds" if difference * expected > 0 else "contradicted"
    return "inconclusive"


def _bip_setting(record: dict) -> dict[str, str]:
    """filter, library, anchored and profile of one record (older records: the thesis defaults)."""
    record = record if isinstance(record, dict) else {}
    axes, cfg = record.get("axes") or {}, record.get("config") or {}
    bip = cfg.get("bip") if isinstance(cfg.get("bip"), dict) else {}
    profile = cfg.get("profile")
    profile = profile.get("name") if isinstance(profile, dict) else profile
    return {"filter": str(axes.get("filter") or bip.get("filter") or "ekf"),
            "library": str(axes.get("library") or bip.get("library") or "per_class"),
            "anchored": "anchored" if bip.get("anchor") else "unanchored",
            "profile": str(profile or "unknown")}


def run_settings(records: pd.DataFrame) -> pd.DataFrame:
    """One row per run (``data``, ``variant``): ``run`` label, ``sweeps``, ``profile``, ``filter``,
    ``library``, ``anchored`` (cells of one run that disagree: their values joined by "/")."""
    columns = ["data", "variant", "run", "sweeps", "profile", "filter", "library", "anchored"]
    rows = []
    for (data, variant), group in records.groupby(["data", "variant"], sort=True):
        settings = [_bip_setting(r) for r in group["record"]] if "record" in group else [{}]
        row = {"data": str(data), "variant": str(variant),
               "sweeps": ", ".join(sorted(group["sweep"].astype(str).unique()))}
        for key in ("profile", "filter", "library", "anchored"):
            row[key] = "/".join(sorted({s.get(key, "unknown") for s in settings}))
        row["run"] = row["variant"] or row["sweeps"]
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def _pick_best(lookup: dict, data: str, variant: str, candidates: list[str], seg: str,
               table: str, classification: str, metric: str) -> str:
    """The candidate model with the highest measured mean (first in thesis order on ties)."""
    def mean(model: str) -> float:
        m = lookup.get(Quantity(model, seg, table, classification, metric, variant).key(data))
        return m[0] if m and m[2] > 0 and math.isfinite(m[0]) else -math.inf
    return max(candidates, key=lambda m: (mean(m), -candidates.index(m)))


def _thesis_comparisons(run: dict, configs: set, lookup: dict) -> list[Comparison]:
    """Findings 1-5 and the baselines B1/B2, for the configurations the run has."""
    v, out = run["variant"], []

    def add(finding, a, b, expected):
        if (a.model, a.segmentation) in configs and (b.model, b.segmentation) in configs:
            out.append(Comparison(finding, a, b, expected))

    def q(model, seg, table, classification, metric, baseline=""):
        return Quantity(model, seg, table, classification, metric, v, baseline)

    for seg in ("seg", "segw"):
        add("1", q("cl", seg, "4.4", "optimal", "bip_mse"), q("cl", "noseg", "4.4", "optimal", "bip_mse"), -1)
    for seg in SEGMENTATION_ORDER:
        add("2", q("rwae_cl", seg, "4.4", "optimal", "bip_time_mean_s"),
            q("cl", seg, "4.4", "optimal", "bip_time_mean_s"), -1)
    for seg in SEGMENTATION_ORDER:
        add("3", q("mtl_rwae", seg, "4.3", "nn", "mse"), q("rwae_cl", seg, "4.3", "nn", "mse"), +1)
    others = [m for m in _ordered({m for m, s in configs if s == "noseg"}) if m != "mtl_rwae"]
    if others:
        best = _pick_best(lookup, run["data"], v, others, "noseg", "4.3", "nn", "accuracy")
        add("4", q("mtl_rwae", "noseg", "4.3", "nn", "accuracy"), q(best, "noseg", "4.3", "nn", "accuracy"), +1)
    for seg in SEGMENTATION_ORDER:
        add("5", q("rwae_cl", seg, "4.4", "optimal", "bip_mse"), q("cl", seg, "4.4", "optimal", "bip_mse"), +1)
    for model, seg in _ordered_configs(configs):
        add("B1", q(model, seg, "4.4", "nn", "bip_mse"), q(model, seg, "4.4", "nn", "hold_mse", "hold"), -1)
    for model, seg in _ordered_configs(configs):
        add("B2", q(model, seg, "4.3", "nn", "accuracy"), q(model, seg, "4.3", "linear", "accuracy", "linear"), +1)
    return out


def _ordered(models) -> list[str]:
    return sorted(models, key=lambda m: (MODEL_ORDER.index(m) if m in MODEL_ORDER else len(MODEL_ORDER), m))


def _ordered_configs(configs: set) -> list[tuple[str, str]]:
    seg_rank = {s: i for i, s in enumerate(SEGMENTATION_ORDER)}
    models = _ordered({m for m, _ in configs})
    return sorted(configs, key=lambda c: (models.index(c[0]), seg_rank.get(c[1], len(seg_rank)), c[1]))


def _partners(runs: pd.DataFrame, run: dict, **want) -> list[dict]:
    """Runs of the same data, profile and anchoring whose settings match ``want``."""
    same = runs[(runs["data"] == run["data"]) & (runs["profile"] == run["profile"])
                & (runs["anchored"] == run["anchored"])]
    for key, value in want.items():
        same = same[same[key] == value]
    return [r for r in same.to_dict("records") if r["variant"] != run["variant"]]


def _variant_comparisons(runs: pd.DataFrame, configs_of: dict) -> list[Comparison]:
    """Finding 6: gated vs single library (6a), EnKF vs EKF (6b), where both runs exist."""
    out = []
    for run in runs.to_dict("records"):
        mine = configs_of[(run["data"], run["variant"])]
        if run["library"] == "single":
            gated = (_partners(runs, run, library="per_class", filter=run["filter"])
                     or _partners(runs, run, library="per_class", filter="ekf"))
            for other in gated:
                for model, seg in _ordered_configs(mine & configs_of[(other["data"], other["variant"])]):
                    out.append(Comparison("6a", Quantity(model, seg, "4.4", "nn", "bip_mse", other["variant"]),
                                          Quantity(model, seg, "4.4", "nn", "bip_mse", run["variant"]), -1))
        elif run["filter"] == "enkf" and run["library"] == "per_class":
            for other in _partners(runs, run, library="per_class", filter="ekf"):
                for model, seg in _ordered_configs(mine & configs_of[(other["data"], other["variant"])]):
                    out.append(Comparison("6b", Quantity(model, seg, "4.4", "optimal", "bip_mse", run["variant"]),
                                          Quantity(model, seg, "4.4", "optimal", "bip_mse", other["variant"]), -1))
    return out


def _configs_of(records: pd.DataFrame) -> tuple[dict, dict]:
    """``{(data, variant): {(model, segmentation), ...}}`` (thesis configurations, not baselines)
    and ``{(data, variant, model, segmentation): done?}``."""
    configs, done = {}, {}
    for key, group in records.groupby(config_key_columns, sort=False):
        data, variant, model, seg = (str(k) for k in key)
        if model in BASELINE_MODELS:
            continue
        configs.setdefault((data, variant), set()).add((model, seg))
        done[(data, variant, model, seg)] = bool((group["status"] == "done").any())
    return configs, done


def comparisons(summary: pd.DataFrame, records: pd.DataFrame) -> list[tuple[dict, Comparison]]:
    """``(run, comparison)`` for every finding the records allow, in :data:`FINDINGS` order."""
    runs = run_settings(records)
    configs_of, _ = _configs_of(records)
    lookup = lookup_summary(summary)
    pairs = []
    for run in runs.to_dict("records"):
        if run["library"] == "per_class":  # findings 1-5 are about the gated pipeline
            mine = configs_of.get((run["data"], run["variant"]), set())
            pairs += [(run, c) for c in _thesis_comparisons(run, mine, lookup)]
    by_variant = {(r["data"], r["variant"]): r for r in runs.to_dict("records")}
    for data in runs["data"].unique():
        pairs += [(by_variant[(data, c.a.variant)], c)
                  for c in _variant_comparisons(runs[runs["data"] == data], configs_of)]
    order = {f: i for i, f in enumerate(FINDINGS)}
    return sorted(pairs, key=lambda p: order[p[1].finding])  # stable: data, run, comparison order kept


def _value(lookup: dict, data: str, q: Quantity, done: dict) -> dict:
    """mean, std, n of a quantity (n 0 when not measured) and whether its cell finished."""
    finished = done.get((str(data), q.variant, q.model, q.segmentation), False)
    mean, std, n = lookup.get(q.key(data), (math.nan, math.nan, 0)) if finished else (math.nan, math.nan, 0)
    if not math.isfinite(mean):
        n = 0
    return {"mean": mean, "std": 0.0 if q.baseline and n else std, "n": int(n), "failed": not finished}


def findings_frame(summary: pd.DataFrame, records: pd.DataFrame) -> pd.DataFrame:
    """One tidy row per comparison (see module doc): ``finding, data, run, profile, filter, library,
    anchored, {a,b}_{model,segmentation,variant,baseline,table,classification,metric,mean,std,n,
    failed,dofs,cells}, difference, combined_std, expected, verdict`` (``cells``: the cell ids the
    quantity pools, space-separated)."""
    lookup = lookup_summary(summary)
    _, done = _configs_of(records)
    cells = {tuple(str(k) for k in key): " ".join(sorted(g["cell_id"].astype(str)))
             for key, g in records.groupby(config_key_columns, sort=False)}
    rows = []
    for run, c in comparisons(summary, records):
        row = {"finding": c.finding, "data": run["data"], "run": run["run"], "profile": run["profile"],
               "filter": run["filter"], "library": run["library"], "anchored": run["anchored"]}
        for side, q in (("a", c.a), ("b", c.b)):
            v = _value(lookup, run["data"], q, done)
            dofs = lookup.get(Quantity(q.model, q.segmentation, "4.4", q.classification if q.table == "4.4"
                                       else "optimal", "bip_dofs", q.variant).key(run["data"]))
            row.update({f"{side}_{k}": getattr(q, k) for k in ("model", "segmentation", "variant", "baseline",
                                                               "table", "classification", "metric")})
            row.update({f"{side}_{k}": val for k, val in v.items()})
            row[f"{side}_dofs"] = dofs[0] if dofs and dofs[2] else math.nan
            row[f"{side}_cells"] = cells.get((str(run["data"]), q.variant, q.model, q.segmentation), "")
        diff = row["a_mean"] - row["b_mean"] if row["a_n"] and row["b_n"] else math.nan
        se = combined_std(row["a_std"], row["a_n"], row["b_std"], row["b_n"],
                          constant_a=bool(c.a.baseline), constant_b=bool(c.b.baseline)) \
            if math.isfinite(diff) else math.nan
        row.update(difference=diff, combined_std=se, expected="A < B" if c.expected < 0 else "A > B",
                   verdict=decide(diff, se, row["a_n"], row["b_n"], c.expected,
                                  constant_a=bool(c.a.baseline), constant_b=bool(c.b.baseline)))
        rows.append(row)
    return pd.DataFrame(rows)

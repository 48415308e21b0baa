"""The findings table: which results of the thesis hold in these records, by a stated rule.

Pure functions over the seed summary (:func:`~regen_bench.reporting.tablebase.summarise_metrics`:
mean, sample std and count over refit seeds per configuration, table, classification and metric)
and the collected records (one row per cell, ``Results.records``):

- :func:`run_settings`: one row per run (data set and ``variant``, the rows of Tables 4.3/4.4)
  with its setting read from the records' config (:mod:`regen_bench.reporting.runs`): filter,
  library, anchored, selection, input, profile;
- :func:`comparisons`: the comparisons of every finding (:data:`FINDINGS`) a run's records allow;
- :func:`findings_frame`: one tidy row per comparison: both quantities (names, cells, mean, std,
  n), the difference, the combined std and the verdict of :func:`decide`.

:mod:`regen_bench.reporting.findings_table` renders the frame (md/csv/tex). The verdict rule
(:data:`VERDICT_RULE`, :mod:`regen_bench.reporting.statistics`): where both quantities have
per-recording values (``per_recording.csv``), the difference is paired by test recording (means
over refit seeds; by outer fold and recording under K-fold), with a bootstrap CI over test
recordings and a sign-flip p, Holm-adjusted over the table; "holds"/"contradicted" when the
adjusted p < 0.05 (the sign decides), "equivalent" for finding 3 (TOST within ±10 %), finding 4
an intersection-union test against every other No Seg configuration. Where a side has no
per-recording values (records written before they existed), the seed rule of the older
records decides (``unit`` says which): |d| > 2 SE with SE = sqrt(s_A^2/n_A + s_B^2/n_B) over
refit seeds, a baseline a constant (its term 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from regen_bench.reporting.baseline_rows import BASELINE_MODELS
from regen_bench.reporting.collect import MODEL_ORDER, SEGMENTATION_ORDER, config_key_columns
from regen_bench.reporting.findings_rows import decide_rows, load_per_recording, recording_stats
from regen_bench.reporting.runs import SETTING_DEFAULTS, partners, run_settings
from regen_bench.reporting.tablebase import lookup_summary

__all__ = ["FINDINGS", "VERDICTS", "VERDICT_RULE", "AA_FALSE_SHARE", "Quantity", "Comparison", "combined_std",
           "decide", "decide_equivalent_by_seeds", "run_settings", "comparisons", "findings_frame",
           "load_per_recording"]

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
          "(thesis 4.3, line 456, Table 4.3): MSE of MTL RWAE equivalent to RWAE + CL's within ±10 % of "
          "RWAE + CL's MSE per segmentation (TOST; 'equivalent' holds the claim)"),
    "4": ("No Seg MTL RWAE most accurate",
          "MTL RWAE without segmentation has the highest accuracy (thesis Table 4.3; 5.2: the "
          "segmented models are less accurate): its NN accuracy > every other No Seg configuration's "
          "(intersection-union test: each comparison must hold)"),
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
    "6c": ("Tuned BIP beats intprim's recipe",
           "beyond the thesis: the BIP whose basis cap and noise scale are chosen by cross-validation "
           "(bip=tuned) infers the controlled agent better than intprim's fixed recipe: BIP MSE "
           "(optimal) of the tuned cell < the thesis-selection cell, same configuration, data, "
           "profile, filter, library and anchoring"),
    "B1": ("BIP beats holding still",
           "baseline: the pipeline's BIP MSE (NN classification) < holding the start pose, per "
           "configuration"),
    "B2": ("Classifier beats linear baseline",
           "baseline: the NN accuracy > the causal logistic regression's (Table 4.3 baselines), per "
           "configuration"),
}
VERDICTS = ("holds", "contradicted", "inconclusive", "equivalent", "inconclusive (single run)", "not measured")
#: A/A calibration (tests/test_statistics.py): share of false "holds"/"contradicted" verdicts of
#: 400 simulated A/A comparisons (20 recordings, 3 seeds a side), per row and with Holm over
#: tables of 20 rows, nominal 0.05
AA_FALSE_SHARE = (0.0575, 0.0025)
VERDICT_RULE = (
    "Verdict (unit of resampling: the test recording): A − B is paired by test recording (each "
    "side's mean over its refit seeds; under outer K-fold, by fold and recording), its 95 % CI a "
    "percentile bootstrap over test recordings (scipy.stats.bootstrap), p two-sided from a sign-flip "
    "permutation test, Holm-adjusted over all rows of this table (statsmodels multipletests); "
    "'holds' when the adjusted p < 0.05 and A − B has the sign the finding predicts, 'contradicted' "
    "when it has the other, else 'inconclusive'. Finding 3 is an equivalence claim: 'equivalent' "
    "when the TOST p (paired, margin ±10 % of B's mean), adjusted, < 0.05; 'contradicted' when the CI "
    "lies wholly outside the margin. Finding 4 is an intersection-union test against every other No "
    "Seg configuration (its p the largest, B the closest competitor). A/A calibration: "
    f"{AA_FALSE_SHARE[0]:.1%} of simulated A/A rows get 'holds'/'contradicted' per row, "
    f"{AA_FALSE_SHARE[1]:.2%} with Holm (nominal 5 %). Rows marked 'seeds' in the unit column lack "
    "per-recording values (records written before per_recording.csv): there the older seed rule "
    "decides, |d| > 2 SE with SE = sqrt(s_A^2/n_A + s_B^2/n_B) over refit seeds (a baseline counts as "
    "a constant, finding 3: |d| + 2 SE < margin is 'equivalent'), no Holm; 'inconclusive (single "
    "run)' when A or B has fewer than two seeds; 'not measured' when a cell failed or its records "
    "lack the metric.")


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
    """Finding ``finding`` predicts A < B (``expected`` -1), A > B (+1) or A equivalent to B (0);
    ``others``: every B of an intersection-union claim (finding 4: ``b`` is the first)."""

    finding: str
    a: Quantity
    b: Quantity
    expected: int
    others: tuple = ()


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


def _thesis_comparisons(run: dict, configs: set) -> list[Comparison]:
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
        add("3", q("mtl_rwae", seg, "4.3", "nn", "mse"), q("rwae_cl", seg, "4.3", "nn", "mse"), 0)
    others = [m for m in _ordered({m for m, s in configs if s == "noseg"}) if m != "mtl_rwae"]
    if others and ("mtl_rwae", "noseg") in configs:  # against every other one, not a chosen one
        bs = tuple(q(m, "noseg", "4.3", "nn", "accuracy") for m in others)
        out.append(Comparison("4", q("mtl_rwae", "noseg", "4.3", "nn", "accuracy"), bs[0], +1, bs))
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


def _variant_comparisons(runs: pd.DataFrame, configs_of: dict) -> list[Comparison]:
    """Finding 6: gated vs single library (6a), EnKF vs EKF (6b), tuned vs intprim selection (6c),
    where both runs exist."""
    out = []
    for run in runs.to_dict("records"):
        mine = configs_of[(run["data"], run["variant"])]

        def pair(finding: str, classification: str, others: list[dict], run_is_a: bool = True) -> None:
            """BIP MSE of ``run`` against each of ``others`` (A < B expected), per shared configuration."""
            for other in others:
                a, b = (run, other) if run_is_a else (other, run)
                for model, seg in _ordered_configs(mine & configs_of[(other["data"], other["variant"])]):
                    out.append(Comparison(finding, Quantity(model, seg, "4.4", classification, "bip_mse", a["variant"]),
                                          Quantity(model, seg, "4.4", classification, "bip_mse", b["variant"]), -1))

        if run["library"] == "single":
            pair("6a", "nn", partners(runs, run, library="per_class", filter=run["filter"])
                 or partners(runs, run, library="per_class", filter="ekf"), run_is_a=False)
        elif run["filter"] == "enkf" and run["library"] == "per_class":
            pair("6b", "optimal", partners(runs, run, library="per_class", filter="ekf"))
        if run["selection"] == "cv":
            pair("6c", "optimal", partners(runs, run, selection="intprim", filter=run["filter"], library=run["library"]))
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
    pairs = []
    for run in runs.to_dict("records"):
        if run["library"] == "per_class":  # findings 1-5 are about the gated pipeline
            mine = configs_of.get((run["data"], run["variant"]), set())
            pairs += [(run, c) for c in _thesis_comparisons(run, mine)]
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


def decide_equivalent_by_seeds(difference: float, se: float, margin: float, n_a: int, n_b: int) -> str:
    """Finding 3's seed rule (records without per-recording values): 'equivalent' when
    |d| + 2 SE < margin, 'contradicted' when |d| - 2 SE > margin, else 'inconclusive'."""
    if n_a < 1 or n_b < 1 or not math.isfinite(difference):
        return "not measured"
    if n_a < 2 or n_b < 2 or not math.isfinite(se):
        return "inconclusive (single run)"
    if abs(difference) + 2.0 * se < margin:
        return "equivalent"
    return "contradicted" if abs(difference) - 2.0 * se > margin else "inconclusive"


def _seed_verdict(c: Comparison, row: dict, margin: float) -> str:
    d, se = row["difference"], row["combined_std"]
    if c.expected == 0:
        return decide_equivalent_by_seeds(d, se, margin, row["a_n"], row["b_n"])
    return decide(d, se, row["a_n"], row["b_n"], c.expected,
                  constant_a=bool(c.a.baseline), constant_b=bool(c.b.baseline))


def _seed_row(lookup: dict, done: dict, cells: dict, run: dict, c: Comparison, b: Quantity) -> dict:
    """The seed-level part of a row: both quantities (mean, std, n over seeds), d and SE."""
    row = {"finding": c.finding, "data": run["data"], "run": run["run"], "profile": run["profile"],
           **{key: run[key] for key in SETTING_DEFAULTS}}
    for side, q in (("a", c.a), ("b", b)):
        v = _value(lookup, run["data"], q, done)
        dofs = lookup.get(Quantity(q.model, q.segmentation, "4.4", q.classification if q.table == "4.4"
                                   else "optimal", "bip_dofs", q.variant).key(run["data"]))
        row.update({f"{side}_{k}": getattr(q, k) for k in ("model", "segmentation", "variant", "baseline",
                                                           "table", "classification", "metric")})
        row.update({f"{side}_{k}": val for k, val in v.items()})
        row[f"{side}_dofs"] = dofs[0] if dofs and dofs[2] else math.nan
        row[f"{side}_cells"] = cells.get((str(run["data"]), q.variant, q.model, q.segmentation), "")
    diff = row["a_mean"] - row["b_mean"] if row["a_n"] and row["b_n"] else math.nan
    row["seed_difference"] = diff
    row["combined_std"] = combined_std(row["a_std"], row["a_n"], row["b_std"], row["b_n"],
                                       constant_a=bool(c.a.baseline), constant_b=bool(b.baseline)) \
        if math.isfinite(diff) else math.nan
    row["difference"] = diff
    return row


def _row(lookup, done, cells, values, run, c: Comparison) -> dict:
    """One row of the frame, its verdict left to :func:`_decide_rows` where per-recording values exist."""
    from regen_bench.reporting.statistics import EQUIVALENCE_MARGIN

    b_mean = lookup.get(c.b.key(run["data"]), (math.nan,))[0]
    margin = EQUIVALENCE_MARGIN * abs(b_mean) if c.expected == 0 else math.nan
    finished = all(done.get((str(run["data"]), q.variant, q.model, q.segmentation), False)
                   for q in (c.a, *(c.others or (c.b,))))
    rec = recording_stats(values, run["data"], c, margin) if finished else None
    b = rec["b_quantity"] if rec else c.b
    row = _seed_row(lookup, done, cells, run, c, b)
    if c.others and rec is None:  # IUT by seeds: the closest competitor's row, every one must hold
        rows = [_seed_row(lookup, done, cells, run, c, q) for q in c.others]
        verdicts = [_seed_verdict(Comparison(c.finding, c.a, q, c.expected), r, margin)
                    for q, r in zip(c.others, rows)]
        row = min(rows, key=lambda r: r["difference"] * c.expected if math.isfinite(r["difference"]) else -math.inf)
        verdict = ("holds" if all(v == "holds" for v in verdicts) else "contradicted" if "contradicted" in verdicts
                   else next((v for v in verdicts if v != "holds"), "inconclusive"))
    else:
        verdict = None if rec else _seed_verdict(c, row, margin)
    row.update(expected={-1: "A < B", 1: "A > B", 0: "A ≈ B (±10 %)"}[c.expected], margin=margin,
               unit="recordings" if rec else "seeds", n_units=rec["n"] if rec else min(row["a_n"], row["b_n"]),
               ci_low=math.nan, ci_high=math.nan, p=math.nan, verdict=verdict)
    if rec:
        row.update(difference=rec["difference"], ci_low=rec["ci_low"], ci_high=rec["ci_high"],
                   p=rec["p_tost"] if c.expected == 0 else rec["p"], _rec=rec, _expected=c.expected)
    elif math.isfinite(row["difference"]) and math.isfinite(row["combined_std"]):
        row.update(ci_low=row["difference"] - 2 * row["combined_std"], ci_high=row["difference"] + 2 * row["combined_std"])
    return row


def findings_frame(summary: pd.DataFrame, records: pd.DataFrame, per_recording: pd.DataFrame | None = None
                   ) -> pd.DataFrame:
    """One tidy row per comparison (see module doc): ``finding, data, run, profile, filter, library,
    anchored, selection, input, {a,b}_{model,segmentation,variant,baseline,table,classification,metric,mean,std,n,
    failed,dofs,cells}, difference, ci_low, ci_high, p, p_holm, unit, n_units, margin,
    seed_difference, combined_std, expected, verdict`` (``cells``: the cell ids the quantity pools,
    space-separated; ``unit``: "recordings" (paired per-recording statistics) or "seeds" (the seed
    rule: no per-recording values); ``difference``: the paired mean difference over test
    recordings, or the difference of the seed means). per_recording: the records'
    per-recording rows (None: read from their cell folders, :func:`load_per_recording`)."""
    lookup = lookup_summary(summary)
    _, done = _configs_of(records)
    cells = {tuple(str(k) for k in key): " ".join(sorted(g["cell_id"].astype(str)))
             for key, g in records.groupby(config_key_columns, sort=False)}
    per_recording = load_per_recording(records) if per_recording is None else per_recording
    values = {tuple(str(k) for k in key): g for key, g in
              per_recording.groupby(["data", "variant", "model", "segmentation"], sort=False)} \
        if len(per_recording) else {}
    rows = [_row(lookup, done, cells, values, run, c) for run, c in comparisons(summary, records)]
    decide_rows(rows)
    return pd.DataFrame(rows)

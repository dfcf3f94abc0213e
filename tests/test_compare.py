"""The comparison of variants' trials (harness.eval.compare): the exact rank test, the effect and
its interval, failures, Holm's correction, the verdicts and the pooled verdict over sequences; each
against the simplest wrong alternative (the band-overlap rule, dropping failed trials, no
correction, a one-sided test)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats as st

from harness.eval.compare import (compare_trials, compare_variants, comparison_pairs, hodges_lehmann, holm,
                                  min_sequences, pooled, pooled_variants, rank_test, trials_to_decide, wilcoxon_signed_rank,
                                  wilson)


def _lognormal(rng, n, median=0.1, sigma=0.3):
    return list(median * np.exp(sigma * rng.standard_normal(n)))


def _bands_touch(a, b) -> bool:
    """The rule the verdicts replace: two variants differ only when their min-max bands are apart."""
    return min(a) <= max(b) and min(b) <= max(a)


def test_rank_test_is_scipys_exact_mann_whitney_without_ties():
    rng = np.random.default_rng(1)
    for n_a, n_b in ((3, 3), (5, 5), (7, 5), (21, 7)):
        a, b = _lognormal(rng, n_a), _lognormal(rng, n_b, 0.13)
        for alt in ("two-sided", "less", "greater"):
            assert rank_test(a, b, alt).p == pytest.approx(st.mannwhitneyu(a, b, alternative=alt, method="exact").pvalue)
    # the extreme: bands apart at 5 trials a side is p = 2 / C(10, 5)
    assert rank_test([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]).p == pytest.approx(2 / math.comb(10, 5))


def test_ties_are_counted_exactly():
    """With ties the conditional permutation distribution is enumerated: check against brute force."""
    from itertools import combinations

    a, b = [1.0, 2.0, 2.0, None], [2.0, 3.0, None, None, 5.0]
    pool = np.array([1.0, 2.0, 2.0, np.inf, 2.0, 3.0, np.inf, np.inf, 5.0])
    ranks = st.rankdata(pool)
    w = ranks[:4].sum()
    mean = 4 * 10 / 2
    sums = [ranks[list(c)].sum() for c in combinations(range(9), 4)]
    brute = np.mean([abs(s - mean) >= abs(w - mean) - 1e-9 for s in sums])
    assert rank_test(a, b).p == pytest.approx(brute)


def test_overlapping_bands_can_be_a_result():
    """21 x 21 trials, every pair ordered but the bands touching: a rule that needs the
    bands apart says no result."""
    a = [0.010 + 0.001 * k for k in range(21)]
    b = [0.030 + 0.001 * k for k in range(20)] + [0.011]  # one trial of b inside a's band
    assert _bands_touch(a, b)
    c = compare_trials(a, b, ("tidy", "destripe"))
    assert c.verdict == "a better" and c.p < 1e-6 and c.prob_a_better > 0.95
    assert c.ratio_lo < c.ratio < c.ratio_hi < 1.0


def test_a_failed_trial_ranks_worst_instead_of_being_dropped():
    """Three very low trials and four failures lose to seven working ones; dropping the failures
    would call the first variant better."""
    a = [0.010, 0.011, 0.012, None, None, None, None]
    b = [0.05, 0.06, 0.07, 0.055, 0.065, 0.075, 0.08]
    dropped = st.mannwhitneyu(a[:3], b, method="exact").pvalue
    assert dropped < 0.05  # the wrong rule's "result"
    c = compare_trials(a, b)
    assert c.verdict != "a better" and c.ok_a == 3 and c.success_p < 0.1
    assert c.ratio < 0.3  # the working trials' ratio is still reported
    assert "works 3/7 vs 7/7" in c.text()
    # all failed against all working: b better when there are enough trials
    c = compare_trials([None] * 6, [0.1] * 6)
    assert c.verdict == "b better" and c.ratio is None and c.success_p < 0.01


def test_two_sided_a_worse_variant_is_called_worse():
    """A one-sided test of 'a lower' would only say 'not significant' here."""
    rng = np.random.default_rng(3)
    a, b = _lognormal(rng, 7, 0.2), _lognormal(rng, 7, 0.1)
    assert rank_test(a, b, "less").p > 0.5
    c = compare_trials(a, b, ("x", "y"))
    assert c.verdict == "b better" and c.winner == "y" and c.ratio > 1.3


def test_holm_keeps_the_family_wise_error_and_no_correction_does_not():
    """Five variants from one distribution, all 10 pairs at 7 trials: a table with any verdict is a
    false alarm. Holm keeps that under alpha; reading the raw p of each pair does not."""
    rng = np.random.default_rng(7)
    names = ["a", "b", "c", "d", "e"]
    pairs = comparison_pairs(names, "all")
    assert len(pairs) == 10
    holm_alarm = raw_alarm = 0
    n = 300
    for _ in range(n):
        trials = {v: _lognormal(rng, 7) for v in names}
        comps = compare_variants(trials, pairs)
        holm_alarm += any(c.verdict in ("a better", "b better") for c in comps)
        raw_alarm += any(c.p < 0.05 for c in comps)
    assert holm_alarm / n <= 0.05 + 2 * math.sqrt(0.05 * 0.95 / n)
    assert raw_alarm / n > 0.15


def test_holm_adjustment_values():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5]


def test_null_false_alarm_rate_and_the_stated_power():
    """Two variants from one distribution: verdicts other than undecided/equivalent at most alpha;
    a real ratio of 0.7 at the trial count :func:`trials_to_decide` asks for is decided with about
    the stated 80 % power."""
    rng = np.random.default_rng(11)
    n = 400
    alarms = sum(compare_trials(_lognormal(rng, 7), _lognormal(rng, 7)).verdict.endswith("better") for _ in range(n))
    assert alarms / n <= 0.05 + 2 * math.sqrt(0.05 * 0.95 / n)
    # the effect of a 0.7 ratio at sigma 0.3: P(a < b) = Phi(-log 0.7 / (0.3 sqrt 2))
    p_less = float(st.norm.cdf(-math.log(0.7) / (0.3 * math.sqrt(2))))
    k = trials_to_decide(p_less)
    assert 10 <= k <= 20
    hits = sum(compare_trials(_lognormal(rng, k, 0.07), _lognormal(rng, k, 0.1)).verdict == "a better" for _ in range(n))
    assert 0.7 <= hits / n <= 0.97


def test_hodges_lehmann_interval_covers_the_true_ratio():
    rng = np.random.default_rng(5)
    n, cover = 300, 0
    for _ in range(n):
        e = hodges_lehmann(_lognormal(rng, 7, 0.08), _lognormal(rng, 7, 0.1))
        cover += e.lo <= 0.8 <= e.hi
    assert cover / n >= 0.93
    assert hodges_lehmann([0.1, 0.2], [0.3, 0.4]).lo is None  # too few trials for 95 %
    assert hodges_lehmann([2.0, 3.0], [1.0, 1.0], log=False).estimate == pytest.approx(1.5)
    with pytest.raises(ValueError):
        hodges_lehmann([0.0, 1.0], [1.0, 2.0])


def test_equivalence_needs_a_narrow_interval_inside_the_margin():
    rng = np.random.default_rng(2)
    tight = compare_trials(_lognormal(rng, 15, 0.1, 0.03), _lognormal(rng, 15, 0.1, 0.03))
    assert tight.verdict == "equivalent" and 0.9 < tight.tost_lo <= tight.tost_hi < 1.11
    wide = compare_trials(_lognormal(rng, 5, 0.1, 0.3), _lognormal(rng, 5, 0.1, 0.3))
    assert wide.verdict == "undecided"
    failing = compare_trials([0.1] * 14 + [None], [0.1] * 15)
    assert failing.verdict != "equivalent"  # a failure is not equivalence


def test_undecided_says_how_many_trials_would_decide():
    c = compare_trials([0.15, 0.16, 0.10, 0.17, 0.14], [0.11, 0.08, 0.13, 0.12, 0.10], ("none", "tidy"))
    assert c.verdict == "undecided" and c.trials_needed is not None and c.trials_needed > 5
    assert f"about {c.trials_needed} trials a side" in c.text()
    assert trials_to_decide(0.5) is None
    assert trials_to_decide(1.0) >= 4  # the exact test needs 4 a side to reach 0.05 at all


def test_comparison_pairs_against_references():
    assert comparison_pairs(["none", "destripe", "tidy", "clean"]) == [
        ("destripe", "none"), ("tidy", "none"), ("clean", "none"), ("destripe", "tidy"), ("clean", "tidy")]
    assert comparison_pairs(["a", "b"], ["tidy"]) == []
    assert len(comparison_pairs(list("abcd"), "all")) == 6


def test_wilson_and_wilcoxon():
    lo, hi = wilson(7, 7)
    assert hi == 1.0 and 0.6 < lo < 0.7
    x = np.random.default_rng(4).normal(0.5, 1.0, 9)
    assert wilcoxon_signed_rank(list(x)) == pytest.approx(st.wilcoxon(x, method="exact").pvalue)
    assert wilcoxon_signed_rank([1, 2, 3, 4, 5, 6]) == pytest.approx(2 / 64)
    assert wilcoxon_signed_rank([1, 2, 3, 4, 5, math.inf]) == pytest.approx(2 / 64)  # a Fail ranks largest
    assert min_sequences() == 6


def test_pooled_over_sequences():
    rng = np.random.default_rng(9)
    per = {f"s{i}": (_lognormal(rng, 5, 0.07), _lognormal(rng, 5, 0.1)) for i in range(8)}
    c = pooled(per, ("tidy", "destripe"), n_boot=400)
    assert c.n_a_better >= 7 and c.p < 0.05 and c.verdict == "a better"
    assert c.ratio_lo < c.ratio < c.ratio_hi and 0.5 < c.ratio < 0.9
    few = pooled(dict(list(per.items())[:5]), ("tidy", "destripe"), n_boot=200)
    assert few.verdict == "undecided" and "cannot reach" in few.note
    # a variant failing every trial on one sequence counts as worse there, not as missing
    per["s0"] = ([None] * 5, _lognormal(rng, 5, 0.1))
    c2 = pooled(per, ("tidy", "destripe"), n_boot=200)
    assert c2.log_ratios[0] == math.inf and c2.per_sequence[0]["ratio"] == math.inf
    comps = pooled_variants({s: {"tidy": a, "destripe": b, "none": b} for s, (a, b) in per.items()},
                            [("tidy", "destripe"), ("tidy", "none")], n_boot=100)
    assert all(x.m == 2 for x in comps)


def test_verdicts_reach_the_table_and_metrics():
    """The run table prints one verdict line per comparison, with p, ratio and interval; no '~'."""
    from types import SimpleNamespace

    from harness.core.run_table import format_table
    from harness.sinks.report import run_summary

    none = [0.15, 0.16, 0.10, 0.17, 0.14, 0.155, 0.165]
    tidy = [0.11, 0.08, 0.13, 0.12, 0.10, 0.09, 0.105]
    variants = {k: SimpleNamespace(metrics={"ate_rmse": float(np.median(t)), "failed": False, "ate_lo": min(t),
                                            "ate_hi": max(t), "ate_trials": t}) for k, t in (("none", none), ("tidy", tidy))}
    comps = compare_variants({"none": none, "tidy": tidy}, comparison_pairs(["none", "tidy"]))
    res = SimpleNamespace(pipeline="tio", dataset="d", sequence="s", n_frames=10, variants=variants, gt_length_m=5.0,
                          comparisons=comps)
    text = format_table(res)
    assert "tidy vs none: tidy better (p 0.0" in text and "ratio 0.7" in text and "95 % CI" in text
    assert " ~ " not in text.splitlines()[1]
    s = run_summary(res)
    assert s["comparisons"][0]["verdict"] == "a better" and s["comparisons"][0]["a"] == "tidy"


def test_sweep_tables_pool_the_sequences(tmp_path):
    """harness sweep's tables: the per-sequence verdicts from each unit, and the pooled verdict."""
    from types import SimpleNamespace

    from harness.sweep.tables import pooled_comparisons, verdict_rows, write_tables

    rng = np.random.default_rng(12)
    units = {}
    for i in range(8):
        tv = {"none": _lognormal(rng, 7, 0.15), "destripe": _lognormal(rng, 7, 0.1), "tidy": _lognormal(rng, 7, 0.07)}
        comps = compare_variants(tv, comparison_pairs(list(tv)))
        units[f"synthetic/s{i}"] = {"key": f"s{i}", "metrics": {
            "dataset": "synthetic", "sequence": f"s{i}", "comparisons": [c.to_dict() for c in comps],
            "variants": {v: {"ate_rmse": float(np.median(t)), "ate_lo": min(t), "ate_hi": max(t), "failed": False,
                             "ate_trials": t} for v, t in tv.items()}}}
    pooled_ = {(c.a, c.b): c for c in pooled_comparisons(units, ("none", "tidy"), n_boot=200)}
    assert set(pooled_) == {("destripe", "none"), ("tidy", "none"), ("destripe", "tidy")}
    assert pooled_[("tidy", "none")].verdict == "a better" and pooled_[("destripe", "tidy")].verdict == "b better"
    header, rows = verdict_rows(units)
    assert header[1:] == ["destripe / none", "tidy / none", "destripe / tidy"] and len(rows) == 8
    assert rows[0][2].startswith(("<", "?"))
    res = SimpleNamespace(units=units, config=SimpleNamespace(pipeline="tio", trials=7), skipped=[], wall_s=1.0,
                          failed=lambda: [])
    write_tables(res, tmp_path)
    md = (tmp_path / "sweep.md").read_text()
    assert "## Pooled over sequences" in md and "| tidy / none | 8 |" in md

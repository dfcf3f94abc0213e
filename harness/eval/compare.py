"""Comparing variants over perturbation trials: a rank test, an effect size with its interval, the
success rates, a verdict, Holm's correction over a table's comparisons, and a verdict pooled over
sequences. Plain functions on lists of per-trial values (lower is better; ``None`` or NaN is a
failed trial).

* **The test** (:func:`rank_test`): Mann-Whitney's rank sum with its *exact* permutation
  distribution, conditional on the ties (midranks; the distribution is counted by dynamic
  programming over the pooled ranks, so it is exact for any trial count and any tie pattern).
  A failed trial ranks worst: all failures tie above every working trial, so a variant that fails
  more often is worse by the test, not dropped from it. Mann-Whitney tests whether one variant's
  trials tend to be lower than the other's, which is what "better" means here; Brunner-Munzel, which
  allows unequal spreads, is not used: at 5-9 trials a side its t approximation is anti-conservative
  and it has no exact small-sample form.
* **The effect** (:func:`hodges_lehmann`): the Hodges-Lehmann estimate of the ratio ``a / b`` (the
  median of the pairwise log-ratios of the working trials) with its exact distribution-free
  confidence interval (Lehmann's: order statistics of the pairwise log-ratios at the critical
  values of the rank-sum distribution; its coverage is at least the level asked for).
* **The success rates** apart: Fisher's exact test and Wilson intervals (:func:`wilson`).
* **The verdict** (:func:`compare_trials`, :func:`compare_variants`): ``"a better"`` or ``"b better"``
  when Holm's corrected p over the table's comparisons is below ``alpha``; ``"equivalent"`` when the
  ratio's ``1 - 2 alpha`` interval lies inside the equivalence margin (two one-sided tests) and the
  success rates do not differ; else ``"undecided"``, with the trials a side that would likely decide
  it (Noether's formula for the observed effect at 80 % power).
* **Over sequences** (:func:`pooled`): a claim about a method. Per sequence the Hodges-Lehmann
  log-ratio; a Wilcoxon signed-rank test over the sequences (exact; fewer than 6 sequences cannot
  reach p < 0.05 two-sided, which the result says); the pooled ratio is the median over sequences,
  with a hierarchical bootstrap interval (sequences resampled, then each sequence's trials).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from itertools import combinations
from typing import Sequence

import numpy as np

ALPHA = 0.05
"""The family-wise error rate of one table's verdicts."""
MARGIN = 1.11
"""Equivalence margin on the ratio: ``1 / MARGIN .. MARGIN`` (about +-10 %)."""
POWER = 0.8
"""The power at which :func:`trials_to_decide` sizes a comparison."""
TEST_NAME = "Mann-Whitney U, exact conditional permutation distribution; failed trials rank worst"
POOLED_TEST_NAME = "Wilcoxon signed-rank over sequences (exact) on per-sequence Hodges-Lehmann log-ratios"

Trials = Sequence[float | None]


def _working(x: Trials) -> np.ndarray:
    """The finite values of ``x`` (the working trials)."""
    v = np.array([np.nan if t is None else float(t) for t in x], dtype=np.float64)
    return v[np.isfinite(v)]


def _with_failures(x: Trials) -> np.ndarray:
    """``x`` with each failed trial as ``+inf`` (worse than every working one)."""
    v = np.array([np.inf if t is None else float(t) for t in x], dtype=np.float64)
    v[np.isnan(v)] = np.inf
    return v


def _midranks(v: np.ndarray) -> np.ndarray:
    """Ranks 1..N of ``v``, ties given their mean rank (``+inf`` values tie with each other)."""
    order = np.argsort(v, kind="mergesort")
    s = v[order]
    ranks = np.empty(len(v), dtype=np.float64)
    i = 0
    while i < len(s):
        j = i
        while j + 1 < len(s) and (s[j + 1] == s[i]):
            j += 1
        ranks[order[i:j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return ranks


def rank_sum_distribution(ranks: np.ndarray, n_a: int) -> tuple[np.ndarray, np.ndarray]:
    """The exact null distribution of the sum of ``n_a`` of the pooled ``ranks`` drawn without
    replacement: ``(sums, probabilities)``. Midranks are half-integers, so the sums are counted in
    half units; the count is a dynamic programme over items x subset size x sum."""
    w = np.rint(2.0 * np.asarray(ranks, dtype=np.float64)).astype(np.int64)
    total = int(w.sum())
    # counts[k, s]: the number of k-subsets of the items seen so far with doubled rank sum s
    counts = np.zeros((n_a + 1, total + 1), dtype=np.float64)
    counts[0, 0] = 1.0
    for wi in w:
        counts[1:, wi:] = counts[1:, wi:] + counts[:-1, : total + 1 - wi]
    dist = counts[n_a]
    nz = np.nonzero(dist)[0]
    p = dist[nz] / dist.sum()
    return nz / 2.0, p


@lru_cache(maxsize=256)
def _untied_distribution(n_a: int, n_b: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rank_sum_distribution` of ranks 1..n_a+n_b (no ties), cached by the sizes."""
    return rank_sum_distribution(np.arange(1, n_a + n_b + 1, dtype=np.float64), n_a)


@dataclass(frozen=True)
class RankTest:
    """:func:`rank_test`'s outcome."""

    p: float
    """The p value for the alternative asked for."""
    prob_less: float
    """``P(a < b) + P(a = b) / 2`` over all trial pairs (the common-language effect size; a failed
    trial is worse than a working one, two failures tie)."""
    n_a: int
    n_b: int
    alternative: str


def rank_test(a: Trials, b: Trials, alternative: str = "two-sided") -> RankTest:
    """Mann-Whitney's test of ``a`` against ``b``, failed trials ranked worst (module docstring).

    ``alternative``: ``"two-sided"``; ``"less"`` (``a`` tends lower than ``b``); ``"greater"``."""
    if alternative not in ("two-sided", "less", "greater"):
        raise ValueError(f"alternative must be two-sided, less or greater, got {alternative!r}")
    va, vb = _with_failures(a), _with_failures(b)
    n_a, n_b = len(va), len(vb)
    if n_a == 0 or n_b == 0:
        return RankTest(1.0, 0.5, n_a, n_b, alternative)
    less = (va[:, None] < vb[None, :]).sum() + 0.5 * (va[:, None] == vb[None, :]).sum()
    prob_less = float(less) / (n_a * n_b)
    ranks = _midranks(np.concatenate([va, vb]))
    w = float(ranks[:n_a].sum())
    if np.all(ranks == np.rint(ranks)) and len(np.unique(ranks)) == len(ranks):  # no ties: one null per size
        sums, probs = _untied_distribution(n_a, n_b)
    else:
        sums, probs = rank_sum_distribution(ranks, n_a)
    eps = 1e-9
    if alternative == "less":
        p = probs[sums <= w + eps].sum()
    elif alternative == "greater":
        p = probs[sums >= w - eps].sum()
    else:
        mean = n_a * (n_a + n_b + 1) / 2.0
        p = probs[np.abs(sums - mean) >= abs(w - mean) - eps].sum()
    return RankTest(float(min(1.0, p)), prob_less, n_a, n_b, alternative)


def _u_critical(m: int, n: int, level: float) -> int | None:
    """The largest ``k`` with ``P(U < k) <= (1 - level) / 2`` under the no-ties null (``U`` the
    Mann-Whitney count for sizes ``m``, ``n``); None when even ``k = 1`` is too wide a tail."""
    sums, probs = _untied_distribution(m, n)
    u = np.rint(sums - m * (m + 1) / 2.0).astype(int)
    cdf = np.cumsum(probs)  # P(U <= u[i]); u is 0..mn in order
    tail = (1.0 - level) / 2.0
    ok = np.nonzero(cdf <= tail + 1e-12)[0]
    if len(ok) == 0:
        return None
    return int(u[ok[-1]]) + 1  # P(U <= k - 1) <= tail


@dataclass(frozen=True)
class Effect:
    """The Hodges-Lehmann estimate and its interval (a ratio ``a / b``, or a shift ``a - b``)."""

    estimate: float | None
    lo: float | None
    hi: float | None
    level: float


def hodges_lehmann(a: Trials, b: Trials, level: float = 0.95, log: bool = True) -> Effect:
    """The Hodges-Lehmann estimate of ``a / b`` (``log``: over the pairwise log-ratios of the
    working trials, which must be positive) or of ``a - b``, with Lehmann's exact interval at
    ``level`` (None bounds when the trials are too few for that level)."""
    va, vb = _working(a), _working(b)
    if len(va) == 0 or len(vb) == 0:
        return Effect(None, None, None, level)
    if log:
        if (va <= 0).any() or (vb <= 0).any():
            raise ValueError("hodges_lehmann(log=True) needs positive values")
        va, vb = np.log(va), np.log(vb)
    d = np.sort((va[:, None] - vb[None, :]).ravel())
    est = float(np.median(d))
    k = _u_critical(len(va), len(vb), level)
    lo = hi = None
    if k is not None and k <= len(d):
        lo, hi = float(d[k - 1]), float(d[len(d) - k])
    f = math.exp if log else (lambda x: x)
    return Effect(f(est), None if lo is None else f(lo), None if hi is None else f(hi), level)


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson's score interval for ``k`` successes out of ``n``."""
    if n == 0:
        return 0.0, 1.0
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + level / 2.0))
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def trials_to_decide(prob_less: float, alpha: float = ALPHA, power: float = POWER) -> int | None:
    """Trials a side that would likely (``power``) make a two-sided rank test at ``alpha`` reject,
    for an effect of ``prob_less`` (Noether's formula, equal sizes), and never fewer than the exact
    test needs to reach ``alpha`` at all; None when the effect is too small to size (``|P - 1/2|``
    under 0.02: more than a few hundred trials)."""
    from scipy.stats import norm

    delta = abs(prob_less - 0.5)
    if delta < 0.02:
        return None
    z = float(norm.ppf(1 - alpha / 2)) + float(norm.ppf(power))
    n = math.ceil(z * z / (6.0 * delta * delta))
    n_min = 1
    while 2.0 / math.comb(2 * n_min, n_min) > alpha:
        n_min += 1
    return max(n, n_min)


def verdict_text(verdict: str, a: str, b: str) -> str:
    """A verdict as a table prints it: ``a better`` / ``b better`` with the variant's name."""
    return f"{a} better" if verdict == "a better" else f"{b} better" if verdict == "b better" else verdict


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values (family-wise error control over ``p``)."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out = [1.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * float(p[i])))
        out[i] = running
    return out


@dataclass
class Comparison:
    """Two variants' trials on one sequence, and the verdict (``a`` and ``b`` are their names)."""

    a: str
    b: str
    n_a: int
    n_b: int
    ok_a: int
    ok_b: int
    p: float
    """Two-sided rank test (:data:`TEST_NAME`)."""
    prob_a_better: float
    """``P(a < b) + P(a = b) / 2`` over the trial pairs."""
    ratio: float | None
    """Hodges-Lehmann estimate of ``a / b`` over the working trials."""
    ratio_lo: float | None
    ratio_hi: float | None
    """Its exact 95 % interval (None where the trials are too few)."""
    tost_lo: float | None
    tost_hi: float | None
    """Its ``1 - 2 alpha`` interval, which the equivalence verdict reads."""
    success_p: float
    """Fisher's exact test of the two success rates."""
    success_a: tuple[float, float]
    success_b: tuple[float, float]
    """Wilson 95 % intervals of the success rates."""
    p_holm: float | None = None
    m: int = 1
    """The number of comparisons Holm's correction ran over."""
    verdict: str = "undecided"
    """``a better``, ``b better``, ``equivalent`` or ``undecided``."""
    trials_needed: int | None = None
    """Undecided: trials a side that would likely decide it (None: too small an effect to size)."""
    alpha: float = ALPHA
    margin: float = MARGIN
    test: str = TEST_NAME

    @property
    def winner(self) -> str | None:
        return self.a if self.verdict == "a better" else self.b if self.verdict == "b better" else None

    def text(self) -> str:
        """One line: the verdict with its p, ratio and interval."""
        head = verdict_text(self.verdict, self.a, self.b)
        ratio = "-" if self.ratio is None else f"{self.ratio:.2f}"
        ci = "" if self.ratio_lo is None else f" (95 % CI {self.ratio_lo:.2f}-{self.ratio_hi:.2f})"
        ok = "" if self.ok_a == self.n_a and self.ok_b == self.n_b else \
            f"; works {self.ok_a}/{self.n_a} vs {self.ok_b}/{self.n_b} (Fisher p {_p(self.success_p)})"
        more = ""
        if self.verdict == "undecided":
            more = f"; about {self.trials_needed} trials a side would likely decide it" if self.trials_needed else \
                "; too small a difference to size"
        holm_s = "" if self.m <= 1 or self.p_holm is None else f", Holm {_p(self.p_holm)} over {self.m}"
        return (f"{self.a} vs {self.b}: {head} (p {_p(self.p)}{holm_s}; ratio {ratio}{ci}; "
                f"P({self.a} lower) {self.prob_a_better:.2f}{ok}{more})")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["success_a"], d["success_b"] = list(self.success_a), list(self.success_b)
        return d


def _p(p: float) -> str:
    return f"{p:.2g}" if p >= 1e-4 else "< 1e-4"


def compare_trials(a: Trials, b: Trials, names: tuple[str, str] = ("a", "b"), alpha: float = ALPHA,
                   margin: float = MARGIN) -> Comparison:
    """One comparison, its verdict read at the raw p (:func:`compare_variants` corrects for many)."""
    from scipy.stats import fisher_exact

    rt = rank_test(a, b)
    eff = hodges_lehmann(a, b, 0.95)
    tost = hodges_lehmann(a, b, 1.0 - 2.0 * alpha)
    ok_a, ok_b = len(_working(a)), len(_working(b))
    n_a, n_b = len(a), len(b)
    if ok_a == n_a and ok_b == n_b:
        sp = 1.0
    else:
        sp = float(fisher_exact([[ok_a, n_a - ok_a], [ok_b, n_b - ok_b]])[1])
    c = Comparison(names[0], names[1], n_a, n_b, ok_a, ok_b, rt.p, rt.prob_less, eff.estimate, eff.lo, eff.hi,
                   tost.lo, tost.hi, sp, wilson(ok_a, n_a), wilson(ok_b, n_b), alpha=alpha, margin=margin)
    _decide(c, rt.p, 1)
    return c


def _decide(c: Comparison, p_adj: float, m: int) -> None:
    c.p_holm, c.m = p_adj, m
    c.trials_needed = None
    if p_adj < c.alpha:
        c.verdict = "a better" if c.prob_a_better > 0.5 else "b better"
        return
    inside = (c.tost_lo is not None and c.tost_hi is not None
              and 1.0 / c.margin <= c.tost_lo and c.tost_hi <= c.margin)
    if inside and c.success_p >= c.alpha and c.ok_a == c.n_a and c.ok_b == c.n_b:
        c.verdict = "equivalent"
        return
    c.verdict = "undecided"
    c.trials_needed = trials_to_decide(c.prob_a_better, c.alpha / m)


def comparison_pairs(variants: Sequence[str], references: Sequence[str] | str = ("none", "tidy")
                     ) -> list[tuple[str, str]]:
    """Which pairs a table compares: ``"all"`` every pair, else each variant against each of the
    ``references`` present (``(variant, reference)``, a pair once)."""
    vs = list(variants)
    if references == "all":
        return list(combinations(vs, 2))
    out: list[tuple[str, str]] = []
    seen: set[frozenset] = set()
    for ref in references:
        if ref not in vs:
            continue
        for v in vs:
            key = frozenset((v, ref))
            if v != ref and key not in seen:
                seen.add(key)
                out.append((v, ref))
    return out


def compare_variants(trials: dict[str, Trials], pairs: Sequence[tuple[str, str]], alpha: float = ALPHA,
                     margin: float = MARGIN) -> list[Comparison]:
    """Every pair compared, Holm's correction over all of them, each verdict at the corrected p."""
    comps = [compare_trials(trials[a], trials[b], (a, b), alpha, margin) for a, b in pairs]
    adj = holm([c.p for c in comps])
    for c, pa in zip(comps, adj):
        _decide(c, pa, len(comps))
    return comps


# -- over sequences ------------------------------------------------------------------------------
def _seq_log_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """One sequence's Hodges-Lehmann log-ratio of ``a / b`` (``+inf`` for failures: ``a`` never
    working while ``b`` does; ``-inf`` the other way; NaN when neither works)."""
    fa, fb = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(fa) == 0 and len(fb) == 0:
        return math.nan
    if len(fa) == 0:
        return math.inf
    if len(fb) == 0:
        return -math.inf
    return float(np.median((np.log(fa)[:, None] - np.log(fb)[None, :]).ravel()))


def wilcoxon_signed_rank(x: Sequence[float]) -> float:
    """Two-sided exact Wilcoxon signed-rank p of ``x`` (zeros dropped, ties by midranks; the
    distribution counted exactly as :func:`rank_sum_distribution` does); ``+-inf`` rank largest."""
    v = np.asarray([t for t in x if t != 0 and not math.isnan(t)], dtype=np.float64)
    n = len(v)
    if n == 0:
        return 1.0
    r = _midranks(np.abs(v))
    w_plus = float(r[v > 0].sum())
    # each rank is in the positive set or not, independently with probability 1/2
    w2 = np.rint(2 * r).astype(np.int64)
    total = int(w2.sum())
    dist = np.zeros(total + 1)
    dist[0] = 1.0
    for wi in w2:
        dist[wi:] = dist[wi:] + dist[: total + 1 - wi].copy()
    sums = np.nonzero(dist)[0]
    probs = dist[sums] / dist.sum()
    mean = total / 4.0
    p = probs[np.abs(sums / 2.0 - mean) >= abs(w_plus - mean) - 1e-9].sum()
    return float(min(1.0, p))


@dataclass
class PooledComparison:
    """Two variants over sequences: ``a / b`` per sequence and pooled, the test and the verdict."""

    a: str
    b: str
    sequences: list[str]
    log_ratios: list[float]
    """Per sequence (``+inf``: ``a`` failed every trial where ``b`` worked)."""
    n_a_better: int
    """Sequences on which ``a``'s ratio is below 1."""
    p: float
    ratio: float | None
    """exp of the median per-sequence log-ratio."""
    ratio_lo: float | None
    ratio_hi: float | None
    """Hierarchical bootstrap 95 % interval (sequences, then trials)."""
    p_holm: float | None = None
    m: int = 1
    verdict: str = "undecided"
    note: str = ""
    test: str = POOLED_TEST_NAME
    alpha: float = ALPHA
    per_sequence: list[dict] = field(default_factory=list)

    def text(self) -> str:
        head = verdict_text(self.verdict, self.a, self.b)
        r = ratio_text(self.ratio)
        ci = "" if self.ratio_lo is None else f" (95 % CI {ratio_text(self.ratio_lo)}-{ratio_text(self.ratio_hi)})"
        holm_s = "" if self.m <= 1 or self.p_holm is None else f", Holm {_p(self.p_holm)} over {self.m}"
        note = f"; {self.note}" if self.note else ""
        return (f"{self.a} vs {self.b}: {head} (Wilcoxon p {_p(self.p)}{holm_s}; pooled ratio {r}{ci}; "
                f"{self.a} lower on {self.n_a_better} of {len(self.log_ratios)} sequences{note})")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["log_ratios"] = [None if not math.isfinite(x) else x for x in self.log_ratios]
        d["log_ratios_inf"] = [0 if math.isfinite(x) else (1 if x > 0 else -1) for x in self.log_ratios]
        return d


def min_sequences(alpha: float = ALPHA) -> int:
    """The fewest sequences with which a two-sided exact signed-rank test can reach ``alpha``."""
    n = 1
    while 2.0 / 2 ** n >= alpha:
        n += 1
    return n


def pooled(per_sequence: dict[str, tuple[Trials, Trials]], names: tuple[str, str] = ("a", "b"),
           alpha: float = ALPHA, n_boot: int = 2000, seed: int = 0) -> PooledComparison:
    """Two variants' trials on each sequence (``{sequence: (a trials, b trials)}``) pooled into one
    verdict (read at the raw p; :func:`pooled_variants` corrects for many pairs)."""
    seqs = list(per_sequence)
    arrs = [(_with_failures(a), _with_failures(b)) for a, b in per_sequence.values()]
    lr = [_seq_log_ratio(a, b) for a, b in arrs]
    keep = [i for i, x in enumerate(lr) if not math.isnan(x)]
    x = [lr[i] for i in keep]
    p = wilcoxon_signed_rank(x)
    ratio = lo = hi = None
    if x:
        ratio = _exp(_median(x))
        rng = np.random.default_rng(seed)
        boots = np.empty(n_boot)
        for k in range(n_boot):
            pick = rng.integers(0, len(keep), len(keep))
            vals = []
            for j in pick:
                a, b = arrs[keep[j]]
                vals.append(_seq_log_ratio(a[rng.integers(0, len(a), len(a))], b[rng.integers(0, len(b), len(b))]))
            vals = [v for v in vals if not math.isnan(v)]
            boots[k] = _median(vals) if vals else np.nan
        boots = boots[~np.isnan(boots)]
        if len(boots):  # order statistics, not interpolation: a bootstrap median may be infinite
            lo = _exp(float(np.quantile(boots, 0.025, method="inverted_cdf")))
            hi = _exp(float(np.quantile(boots, 0.975, method="inverted_cdf")))
    note = ""
    if len(x) < min_sequences(alpha):
        note = f"{len(x)} sequences cannot reach p < {alpha:g} (a signed-rank test needs {min_sequences(alpha)})"
    per = [{"sequence": seqs[i], "log_ratio": None if not math.isfinite(lr[i]) else lr[i],
            "ratio": None if math.isnan(lr[i]) else _exp(lr[i])} for i in range(len(seqs))]
    c = PooledComparison(names[0], names[1], [seqs[i] for i in keep], x, sum(v < 0 for v in x), p, ratio, lo, hi,
                         note=note, alpha=alpha, per_sequence=per)
    _decide_pooled(c, p, 1)
    return c


def _median(x: Sequence[float]) -> float:
    """The median, where an infinite middle value wins over the finite one beside it (a sequence
    whose variant failed everywhere) instead of giving NaN against an infinity of the other sign."""
    v = np.sort(np.asarray(x, dtype=np.float64))
    n = len(v)
    lo, hi = float(v[(n - 1) // 2]), float(v[n // 2])
    if lo == hi:
        return lo
    if math.isinf(lo) and math.isinf(hi):
        return 0.0
    if math.isinf(lo) or math.isinf(hi):
        return lo if math.isinf(lo) else hi
    return 0.5 * (lo + hi)


def ratio_text(r: float | None) -> str:
    """A ratio for a table: two decimals; ``0`` / ``inf`` where the second / first variant failed
    every trial on the sequences that decide it."""
    if r is None:
        return "-"
    if r == 0.0 or math.isinf(r):
        return "0" if r == 0.0 else "inf"
    return f"{r:.2f}"


def _exp(x: float) -> float:
    return math.inf if x == math.inf else 0.0 if x == -math.inf else math.exp(x)


def _decide_pooled(c: PooledComparison, p_adj: float, m: int) -> None:
    c.p_holm, c.m = p_adj, m
    if p_adj < c.alpha and c.ratio is not None and c.ratio != 1.0:
        c.verdict = "a better" if c.ratio < 1.0 else "b better"
    else:
        c.verdict = "undecided"


def pooled_variants(trials: dict[str, dict[str, Trials]], pairs: Sequence[tuple[str, str]], alpha: float = ALPHA,
                    n_boot: int = 2000) -> list[PooledComparison]:
    """``trials[sequence][variant]``: every pair pooled over the sequences where both ran, Holm's
    correction over the pairs."""
    out = []
    for a, b in pairs:
        per = {s: (tv[a], tv[b]) for s, tv in trials.items() if a in tv and b in tv}
        out.append(pooled(per, (a, b), alpha, n_boot))
    adj = holm([c.p for c in out])
    for c, pa in zip(out, adj):
        _decide_pooled(c, pa, len(out))
    return out

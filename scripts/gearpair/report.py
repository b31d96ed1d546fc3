"""REPRODUCTION.md from the measured data in a results directory.

Every claim of the paper's results section is one row. The verdict of each row is computed here
from the JSON files by the rule written next to the claim (see ``RULES`` in the generated file);
no verdict is written by hand. The rules compare the model's classes with the paper's words:
"chaos", "n-fold periodic" (Pn), "n-fold quasi-periodic" (quasi-periodic with n closed invariant
curves in the Poincaré section, label ``QPn``; see ``classify.invariant_curves``).

Verdicts: ``reproduced``, ``partly: <how>``, ``not reproduced``, ``no data`` (the files a rule
needs are missing or hold no record in its range: no verdict is given on missing data). The
``partly`` qualifiers say how the claimed motion was seen: ``only as a transient`` (short
transient runs, or a chaotic transient before the attractor), ``with another initial
condition``, ``with continuation``, ``with another phase``, ``with the paper's plain RK4``,
``as another kind of motion`` (the claimed number of point sets, but periodic instead of
quasi-periodic or the reverse), ``not robust`` (the default run shows it, a longer transient or a
finer step does not), ``in part of the range``, ``same start and end only``, ``one of two
measures``, ``in the fixed-IC sweep only``.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .classify import CHAOS, LYAP_CHAOS, QP, class_order
from .output import Record, Result
from .output import load as load_result

#: a regime along the parameter: (label, first value, last value, number of values)
RegimeRun = tuple[str, float, float, int]
#: what a check of a claim finds: (what the model does, verdict, evidence)
Verdict = tuple[str, str, str]
#: (claim id, the paper's claim, what the model does, verdict, evidence)
ClaimRow = tuple[str, str, str, str, str]
Predicate = Callable[[Record], bool]

REPRODUCED, PARTLY, NOT, NODATA, FAILED = ("reproduced", "partly", "not reproduced", "no data",
                                            "check failed")
VERDICTS = (REPRODUCED, PARTLY, NOT, NODATA, FAILED)

# how a "partly" claim was seen
TRANSIENT = "only as a transient"
OTHER_IC = "with another initial condition"
CONTINUATION = "with continuation"
OTHER_PHASE = "with another phase"
PLAIN_RK4 = "with the paper's plain RK4"
OTHER_KIND = "as another kind of motion"
NOT_ROBUST = "not robust"
PART_RANGE = "in part of the range"
ENDS_ONLY = "same start and end only"
ONE_MEASURE = "one of two measures"
FIXED_ONLY = "in the fixed-IC sweep only"


def partly(*how: str) -> str:
    """'partly: a, b' (qualifiers in the given order, each once)."""
    seen = []
    for h in how:
        if h and h not in seen:
            seen.append(h)
    return PARTLY + (": " + ", ".join(seen) if seen else "")


def base(verdict: str) -> str:
    """The verdict without its qualifier: reproduced, partly, not reproduced, no data, ..."""
    return verdict.split(":")[0]


def mode_qualifier(mode: str) -> str:
    """The partly qualifier of a sweep mode label (see Data.all_modes)."""
    if mode.startswith("continuation"):
        return CONTINUATION
    if mode.startswith("short"):
        return TRANSIENT
    if "initial condition" in mode:
        return OTHER_IC
    if mode.startswith("phase"):
        return OTHER_PHASE
    return ""


# ------------------------------------------------------------------------------------------
# helpers on records
def _load_file(path: str) -> Result | None:
    """A result file as an envelope (older files without one are wrapped), None if missing."""
    if not os.path.exists(path):
        return None
    return load_result(path)


def _spots(result: Result | None) -> dict[str, Record]:
    """The spot points of a ``spots-<load>.json`` envelope by their xi ("0.032": {...}); files
    of before the envelope held them as {"spots": {...}}."""
    if not result:
        return {}
    if "spots" in result["meta"]:
        spots: dict[str, Record] = result["meta"]["spots"]
        return spots
    return {f"{r['xi']:g}": r for r in result["records"]}


def label(r: Record) -> str:
    """Regime label of a record: its class, with the number of closed invariant curves for a
    quasi-periodic one (QPn), so that 2-fold and 4-fold quasi-periodic regimes differ."""
    if r["class"] == QP:
        n = r.get("curves")
        return f"QP{n}" if n else QP
    return str(r["class"])


def label_order(lab: str) -> tuple[int, int]:
    if lab.startswith("QP") and lab[2:].isdigit():
        return (1, int(lab[2:]))
    return class_order(lab)


def srt(records: Iterable[Record]) -> list[Record]:
    return sorted(records, key=lambda r: r["value"])


def by_value(records: Iterable[Record]) -> list[tuple[float, str]]:
    """[(value, label)] with one label per parameter value; where several records share a value
    (several initial conditions) the label joins their distinct labels, e.g. "P1/P3"."""
    groups: dict[float, list[str]] = {}
    for r in records:
        groups.setdefault(round(r["value"], 12), []).append(label(r))
    return [(v, "/".join(sorted(set(c), key=label_order))) for v, c in sorted(groups.items())]


def runs(records: Iterable[Record]) -> list[RegimeRun]:
    """Consecutive runs of one label along the parameter: [(label, lo, hi, n values)]."""
    out: list[RegimeRun] = []
    for value, lab in by_value(records):
        if out and out[-1][0] == lab:
            c, lo, _, n = out[-1]
            out[-1] = (c, lo, value, n + 1)
        else:
            out.append((lab, value, value, 1))
    return out


def fmt_runs(rs: Sequence[RegimeRun], limit: int = 40) -> str:
    parts = []
    for c, lo, hi, n in rs[:limit]:
        parts.append(f"{c} {lo:.4f}" + (f"–{hi:.4f}" if n > 1 else "") + f" ({n})")
    if len(rs) > limit:
        parts.append(f"… {len(rs) - limit} more runs")
    return ", ".join(parts)


def in_range(records: Iterable[Record], lo: float, hi: float) -> list[Record]:
    return [r for r in srt(records) if lo - 1e-12 <= r["value"] < hi - 1e-12]


def frac(records: Sequence[Record], pred: Predicate) -> float:
    return (sum(1 for r in records if pred(r)) / len(records)) if records else float("nan")


def is_class(cls: str) -> Predicate:
    return lambda r: r["class"] == cls


def is_qp(n: int | None = None) -> Predicate:
    """Quasi-periodic with n closed invariant curves (positive evidence, classify.py)."""
    return lambda r: r["class"] == QP and (n is None or r.get("curves") == n)


def nearest(records: Sequence[Record], value: float) -> Record | None:
    if not records:
        return None
    return min(records, key=lambda r: abs(r["value"] - value))


def sign(r: Record) -> str:
    band = max(LYAP_CHAOS, 3 * r.get("lyapunov_stderr", 0.0))
    lam = r["lyapunov"]
    return "+" if lam > band else ("−" if lam < -band else "0")


def collapse(seq: Iterable[str], min_len: int = 1) -> list[tuple[str, int]]:
    """Collapse runs of equal symbols into (symbol, length); drop runs shorter than min_len
    (then re-collapse)."""
    rs: list[tuple[str, int]] = []
    for s in seq:
        if rs and rs[-1][0] == s:
            rs[-1] = (s, rs[-1][1] + 1)
        else:
            rs.append((s, 1))
    out: list[tuple[str, int]] = []
    for s, n in (r for r in rs if r[1] >= min_len):
        if out and out[-1][0] == s:
            out[-1] = (s, out[-1][1] + n)
        else:
            out.append((s, n))
    return out


def counter_text(c: Counter[str]) -> str:
    return ", ".join(f"{k} ×{v}" for k, v in sorted(c.items(), key=lambda kv: label_order(kv[0])))


def multiplier(r: Record) -> float | None:
    """Largest Floquet multiplier modulus of a period-n record, exp(lambda n T), T = 2 pi/omega."""
    if not r.get("period"):
        return None
    T = 2 * math.pi / r.get("params", {}).get("omega", 1.0)
    return math.exp(r["lyapunov"] * r["period"] * T)


def chaotic_transient(r: Record) -> int:
    """Periods of chaotic transient: leading 100-period blocks with a clearly positive exponent."""
    k = 0
    for lam in r.get("early_lyapunov", []):
        if lam > 3 * LYAP_CHAOS:
            k += 1
        else:
            break
    return 100 * k


def desc(r: Record | None, se: bool = False) -> str:
    """Short description of a record: class, exponent (± its standard error), multiplier."""
    if r is None:
        return "n/a"
    s = f"{r['class']}"
    if r["class"] == QP and r.get("curves"):
        s += f" ({r['curves']} closed curve{'s' if r['curves'] != 1 else ''})"
    s += f", λ = {r['lyapunov']:+.4f}"
    if se:
        s += f" ± {r.get('lyapunov_stderr', 0.0):.4f}"
    mu = multiplier(r)
    if mu is not None:
        s += f", |μ|max = {mu:.3f}"
    return s


# ------------------------------------------------------------------------------------------
class Data:
    """The records of a results directory (``Data(out)``), or given directly (``Data()`` then
    set the attributes; used by the unit tests of the rules). Missing files give empty lists.
    ``written``: file name -> its envelope as the file has it (``output.plain``), for files
    just written (the reproduction's, without the Poincaré points the rules never read):
    those are not read back."""

    LOADS = ("light", "heavy")

    def __init__(self, out: str | None = None,
                 written: Mapping[str, Result] | None = None) -> None:
        self.out = out
        self.info: dict[str, Any] = {}
        self.sweep: dict[str, list[Record]] = {ld: [] for ld in self.LOADS}
        self.cont: dict[str, dict[str, list[Record]]] = {ld: {"up": [], "down": []}
                                                         for ld in self.LOADS}
        self.ics: dict[str, list[Record]] = {ld: [] for ld in self.LOADS}
        self.phases: dict[str, list[Record]] = {ld: [] for ld in self.LOADS}
        self.spots: dict[str, dict[str, Record]] = {ld: {} for ld in self.LOADS}
        self.short: dict[str, list[Record]] = {ld: [] for ld in self.LOADS}
        if out is None:
            return
        known = written or {}

        def _load(name: str) -> Result | None:
            return known[name] if name in known else _load_file(os.path.join(out, name))

        info = _load("run-info.json")
        self.info = info["meta"] if info else {}
        for load in self.LOADS:
            s = _load(f"sweep-{load}.json")
            self.sweep[load] = s["records"] if s else []
            c = _load(f"sweep-{load}-continuation.json")
            if c:
                self.cont[load] = {"up": [r for r in c["records"] if r["mode"] == "up"],
                                   "down": [r for r in c["records"] if r["mode"] == "down"]}
            m = _load(f"sweep-{load}-ics.json")
            self.ics[load] = m["records"] if m else []
            p = _load(f"sweep-{load}-phases.json")
            self.phases[load] = p["records"] if p else []
            sp = _load(f"spots-{load}.json")
            self.spots[load] = _spots(sp)
            q = _load(f"sweep-{load}-short.json")
            self.short[load] = q["records"] if q else []

    def all_modes(self, load: str, short: bool = True) -> dict[str, list[Record]]:
        """label -> records for every sweep of that load with phi = 0 (the short-transient sweep
        only with short=True: it is evidence for claims, never the model's answer)."""
        d = {"fixed IC (0,0)": self.sweep[load], "continuation up": self.cont[load]["up"],
             "continuation down": self.cont[load]["down"]}
        if self.ics[load]:
            d[f"{len({tuple(r['initial_condition']) for r in self.ics[load]})} initial "
              "conditions"] = self.ics[load]
        if short and self.short[load]:
            d[f"short transient ({self.short[load][0]['transient']} periods)"] = self.short[load]
        return d


def _nodata(what: str) -> Verdict:
    return "n/a", NODATA, f"no data: {what}"


# ------------------------------------------------------------------------------------------
# spot-point claims
def spot_match(kind: str, n: int | None) -> tuple[Predicate, Predicate]:
    """(full predicate, partial predicate) for a claimed motion at a spot point."""
    if kind == "chaos":
        return is_class(CHAOS), (lambda r: False)
    if kind == "P":
        return is_class(f"P{n}"), is_qp(n)
    if kind == "QP":
        return is_qp(n), (lambda r: r["class"] == f"P{n}" or r["class"] == QP)
    raise ValueError(kind)


SPOT_QUALIFIER = {"another initial condition": OTHER_IC, "another phase phi": OTHER_PHASE,
                  "continuation": CONTINUATION, "a short transient": TRANSIENT,
                  "the paper's plain RK4": PLAIN_RK4}


def check_spot(data: Data, load: str, xi: float, kind: str, n: int | None = None) -> Verdict:
    sp = data.spots[load].get(f"{xi:g}") or {}
    by: dict[str, list[Record]] = {}
    for r in sp.get("runs", []):
        by.setdefault(r["tag"], []).append(r)
    if not by.get("default"):
        return _nodata(f"spot point {load} xi = {xi:g} not computed")
    full, part = spot_match(kind, n)
    d = by["default"][0]
    long_ = by.get("long", [None])[0]
    fine = by.get("fine", [None])[0]
    ics = by.get("ic", [])
    ph = by.get("phase", [])
    short = by.get("short", [])
    plain = by.get("plain_rk4", [None])[0]
    plain_f = by.get("plain_rk4_fine", [None])[0]
    cu = nearest(data.cont[load]["up"], xi)
    cd = nearest(data.cont[load]["down"], xi)
    ev = [f"IC (0,0), {d['transient']} transient + {d.get('keep', '?')} kept periods (the "
          f"figure's run): {desc(d, se=True)}, {d.get('clusters', '?')} cluster(s)"
          + (f", settles after {d['settle_periods']} periods" if d.get("settle_periods")
             is not None else "")]
    if long_:
        ev.append(f"{long_['transient']} transient periods: {desc(long_)}")
    if fine:
        ev.append(f"h = T/{fine['params']['stepsPerPeriod']}: {desc(fine)}")
    if plain:
        ev.append(f"plain RK4 as in the paper (no contact location), h = T/"
                  f"{plain['params']['stepsPerPeriod']}: {desc(plain)}")
    if plain_f:
        ev.append(f"plain RK4 h = T/{plain_f['params']['stepsPerPeriod']}: {desc(plain_f)}")
    if short:
        ev.append("short transients: " + "; ".join(f"{r['transient']}: {desc(r)}"
                                                    for r in short))
    if ics:
        ev.append(f"{len(ics)} initial conditions in [−2, 2]²: "
                  + counter_text(Counter(label(r) for r in ics)))
    if ph:
        ev.append("phase phi = k·π/4, k = 0..7: "
                  + ", ".join(label(r) for r in sorted(ph, key=lambda r: r["params"]["phi"])))
    if cu is not None and cd is not None:
        ev.append(f"continuation up at xi = {cu['value']:.4f}: {desc(cu)}; down at "
                  f"{cd['value']:.4f}: {desc(cd)}")
    peaks = (sp.get("point") or {}).get("spectral_peaks")
    if peaks is not None:
        ev.append(f"spectral peaks of x below 3ω (> 5 % of max): {len(peaks)} "
                  f"at f/ω = {', '.join(f'{p:g}' for p in peaks[:8])}"
                  + (" …" if len(peaks) > 8 else ""))
    ct = chaotic_transient(d)
    if ct:
        ev.append(f"from IC (0,0) the first {ct} periods are chaotic (finite-time λ per 100 "
                  "periods: " + ", ".join(f"{x:+.3f}" for x in d["early_lyapunov"][:6]) + ")")
    model = desc(d)
    robust = [r for r in (d, long_, fine) if r is not None]
    others = {"another initial condition": ics, "another phase phi": ph,
              "continuation": [r for r in (cu, cd) if r is not None],
              "a short transient": short,
              "the paper's plain RK4": [r for r in (plain, plain_f) if r is not None]}
    every = robust + [r for rs in others.values() for r in rs]
    if all(full(r) for r in robust):
        extra = [k for k, rs in others.items() if rs and not all(full(r) for r in rs)]
        if extra:
            ev.append("other attractors or answers with " + ", ".join(extra))
        return model, REPRODUCED, "; ".join(ev)
    if full(d):
        ev.append("the claimed motion at IC (0,0) does not survive a longer transient or a "
                  "finer step")
        return model, partly(NOT_ROBUST), "; ".join(ev)
    found = [k for k, rs in others.items() if any(full(r) for r in rs)]
    quals = [SPOT_QUALIFIER[k] for k in found]
    if kind == "chaos" and ct >= 100:
        quals.append(TRANSIENT)
        ev.append(f"chaos as a transient of about {ct} periods before the attractor")
    if quals:
        if found:
            ev.append("the claimed motion appears only with " + ", ".join(found))
        return model, partly(*quals), "; ".join(ev)
    near = [k for k, rs in {"the default run": robust, **others}.items()
            if any(part(r) for r in rs)]
    if near:
        ev.append("the claimed number of point sets appears, but as another kind of motion "
                  "(" + ", ".join(sorted({label(r) for r in every if part(r)},
                                         key=label_order)) + "), with " + ", ".join(near))
        return model, partly(OTHER_KIND), "; ".join(ev)
    return model, NOT, "; ".join(ev)


# ------------------------------------------------------------------------------------------
# regime claims
def check_fraction(data: Data, load: str, lo: float, hi: float, pred: Predicate, lab: str,
                   hi_ok: float = 0.9, part_ok: float = 0.5) -> Verdict:
    recs = in_range(data.sweep[load], lo, hi)
    if not recs:
        return _nodata(f"no {load}-load fixed-IC sweep values in [{lo:g}, {hi:g})")
    f = frac(recs, pred)
    modes = data.all_modes(load)
    fr = {k: frac(in_range(v, lo, hi), pred) for k, v in modes.items() if in_range(v, lo, hi)}
    model = (f"{lab}: {f * 100:.0f} % of {len(recs)} xi values in [{lo:g}, {hi:g}); regimes: "
             + fmt_runs(runs(recs), 12))
    ev = "fraction by mode: " + ", ".join(f"{k} {v * 100:.0f} %" for k, v in fr.items())
    if f >= hi_ok:
        return model, REPRODUCED, ev
    quals = [mode_qualifier(k) for k, v in fr.items() if v >= hi_ok and mode_qualifier(k)]
    if f >= part_ok:
        quals.append(PART_RANGE)
    if quals:
        return model, partly(*quals), ev
    return model, NOT, ev


def chaos_end(records: Iterable[Record]) -> float | None:
    ch = [r["value"] for r in records if r["class"] == CHAOS]
    return max(ch) if ch else None


def check_after_chaos(data: Data, load: str, want: str, n: int, window: float = 0.01
                      ) -> Verdict:
    """Is there an n-fold quasi-periodic regime within `window` after the end of the chaotic
    region?"""
    if not data.sweep[load]:
        return _nodata(f"no {load}-load fixed-IC sweep")
    res: dict[str, tuple[float | None, list[Record]]] = {}
    for k, recs in data.all_modes(load).items():
        if not recs:
            continue
        xc = chaos_end(recs)
        if xc is None:
            res[k] = (None, [])
            continue
        res[k] = (xc, [r for r in srt(recs) if xc < r["value"] <= xc + window])
    xc, after = res.get("fixed IC (0,0)", (None, []))
    if xc is None:
        return "no chaotic region in the fixed-IC sweep", NOT, ""
    model = (f"chaos ends at xi = {xc:.4f}; next {window:g}: " + fmt_runs(runs(after), 10))
    full = is_qp(n)
    def near(r: Record) -> bool:
        return bool(r["class"] == f"P{n}" or r["class"] == QP)

    ev = "; ".join(f"{k}: chaos ends {v[0]:.4f}, then " + fmt_runs(runs(v[1]), 6)
                   for k, v in res.items() if v[0] is not None and k != "fixed IC (0,0)")
    if any(full(r) for r in after):
        return model, REPRODUCED, ev
    where = {k: [r for r in v[1] if full(r)] for k, v in res.items()}
    where = {k: v for k, v in where.items() if v}
    if where:
        return model, partly(*(mode_qualifier(k) for k in where)), ev + (
            f"; {n}-fold quasi-periodic only in another mode: " + "; ".join(
                f"{k} at xi = " + ", ".join(f"{r['value']:.4f}" for r in v)
                for k, v in where.items()))
    if any(near(r) for r in after):
        return model, partly(OTHER_KIND), ev + (
            f"; the {n}-fold structure is there but as periodic motion (or quasi-periodic "
            "with another number of curves)")
    return model, NOT, ev


def check_window(data: Data, load: str, lo: float, hi: float, n: int) -> Verdict:
    """A brief n-fold quasi-periodic window in [lo, hi]: QPn reproduces; Pn partly."""
    full = is_qp(n)
    near = is_class(f"P{n}")
    found = {}
    for k, recs in data.all_modes(load).items():
        w = in_range(recs, lo, hi)
        if w:
            found[k] = w
    fixed = found.get("fixed IC (0,0)", [])
    if not fixed:
        return _nodata(f"no {load}-load fixed-IC sweep values in [{lo:g}, {hi:g})")
    model = f"xi in [{lo:g}, {hi:g}], IC (0,0): " + fmt_runs(runs(fixed), 12)
    ev = "; ".join(f"{k}: " + fmt_runs(runs(v), 8) for k, v in found.items()
                   if k != "fixed IC (0,0)")
    if any(full(r) for r in fixed):
        return model, REPRODUCED, ev
    where = {k: [r for r in v if full(r)] for k, v in found.items()}
    where = {k: v for k, v in where.items() if v}
    if where:
        return model, partly(*(mode_qualifier(k) for k in where)), ev + (
            f"; {n}-fold quasi-periodic only in another mode: " + "; ".join(
                f"{k} at xi = " + ", ".join(f"{r['value']:.4f}" for r in v)
                for k, v in where.items()))
    if any(near(r) for v in found.values() for r in v):
        ps = [r["value"] for r in fixed if near(r)]
        span = f" (IC (0,0): P{n} at {len(ps)} xi values, {min(ps):.4f}–{max(ps):.4f})" if ps \
            else ""
        return model, partly(OTHER_KIND), ev + (f"; an {n}-fold window exists but it is "
                                                f"periodic (P{n})" + span)
    return model, NOT, ev


def regime_sequence(records: Iterable[Record], min_len: int = 3) -> list[str]:
    """Labels (class, QPn for n closed curves) along the parameter, runs of >= min_len."""
    return [s for s, _ in collapse([lab for _, lab in by_value(records)], min_len)]


def check_sequence(data: Data, load: str, want: list[str]) -> Verdict:
    if not data.sweep[load]:
        return _nodata(f"no {load}-load fixed-IC sweep")
    seq = regime_sequence(data.sweep[load])
    model = " → ".join(seq) + " (runs of ≥ 3 xi values)"
    others = {k: regime_sequence(v) for k, v in data.all_modes(load).items()
              if v and k != "fixed IC (0,0)"}
    ev = "; ".join(f"{k}: " + " → ".join(v) for k, v in others.items())
    if seq == want:
        return model, REPRODUCED, ev
    same = [mode_qualifier(k) for k, v in others.items() if v == want and mode_qualifier(k)]
    if same:
        return model, partly(*same), ev + "; the paper's sequence only in another mode"
    if seq and seq[0] == want[0] and seq[-1] == want[-1]:
        return model, partly(ENDS_ONLY), ev + "; same start and end, different intermediate " \
                                              "regimes"
    return model, NOT, ev


def lyap_pattern(records: Iterable[Record], min_len: int = 2) -> list[str]:
    return [s for s, _ in collapse([sign(r) for r in srt(records)], min_len)]


def check_lyap_pattern(data: Data, load: str, want: list[str]) -> Verdict:
    recs = srt(data.sweep[load])
    if not recs:
        return _nodata(f"no {load}-load fixed-IC sweep")
    pat = lyap_pattern(recs)
    model = ("signs of λ along xi (0 = within max(0.002, 3 s.e.) of zero, runs of ≥ 2 xi "
             "values): " + " ".join(pat))
    zeros = [r["value"] for r in recs if sign(r) == "0"]
    ev = (f"λ range {min(r['lyapunov'] for r in recs):+.4f} … "
          f"{max(r['lyapunov'] for r in recs):+.4f}; {len(zeros)} xi values with λ ≈ 0"
          + (f" ({', '.join(f'{z:.4f}' for z in zeros[:10])}{' …' if len(zeros) > 10 else ''})"
             if zeros else "")
          + "; for a periodic orbit λ = log|μ_max|/(nT) lies in [−xi, 0), and equals −xi when "
          "the Floquet multipliers are a complex pair")
    if pat == want:
        return model, REPRODUCED, ev
    if pat and pat[0] == want[0] and pat[-1] == want[-1]:
        return model, partly(ENDS_ONLY), ev
    return model, NOT, ev


def check_brief_chaos_start(data: Data, load: str, lo: float, hi: float) -> Verdict:
    recs = in_range(data.sweep[load], lo, hi)
    if not recs:
        return _nodata(f"no {load}-load fixed-IC sweep values in [{lo:g}, {hi:g})")
    f = frac(recs, is_class(CHAOS))
    model = f"xi in [{lo:g}, {hi:g}), IC (0,0): " + fmt_runs(runs(recs), 8)
    other = {}
    for k, v in data.all_modes(load).items():
        w = in_range(v, lo, hi)
        if k != "fixed IC (0,0)" and w:
            other[k] = frac(w, is_class(CHAOS))
    ph = in_range(data.phases[load], lo, hi)
    if ph:
        other["phases pi/2, pi, 3pi/2"] = frac(ph, is_class(CHAOS))
    ev = "chaos fraction by mode: " + ", ".join(f"{k} {v * 100:.0f} %" for k, v in other.items())
    sp = data.spots[load].get(f"{lo:g}")
    spot_chaos = []
    if sp:
        sh = [r for r in sp["runs"] if r["tag"] == "short"]
        ev += f"; at xi = {lo:g} with short transients: " + ", ".join(
            f"{r['transient']} periods → {r['class']}" for r in sh)
        spot_chaos = [r["tag"] for r in sp["runs"] if r["class"] == CHAOS]
    cts = [chaotic_transient(r) for r in recs]
    ev += (f"; from IC (0,0) {sum(1 for c in cts if c)} of {len(recs)} values start with a "
           f"chaotic transient (up to {max(cts)} periods)")
    if f >= 0.5:
        return model, REPRODUCED, ev
    tag_q = {"short": TRANSIENT, "ic": OTHER_IC, "phase": OTHER_PHASE, "plain_rk4": PLAIN_RK4,
             "plain_rk4_fine": PLAIN_RK4}
    quals = [mode_qualifier(k) if not k.startswith("phases") else OTHER_PHASE
             for k, v in other.items() if v > 0]
    quals += [tag_q.get(t, "") for t in spot_chaos]
    if any(cts):
        quals.append(TRANSIENT)
    quals = [q for q in quals if q]
    if quals:
        return model, partly(*quals), ev
    return model, NOT, ev


def _alternations(records: Iterable[Record]) -> int:
    seq = [s for s, _ in collapse([lab for _, lab in by_value(records)]) if s in ("P1", CHAOS)]
    return sum(1 for a, b in zip(seq, seq[1:]) if a != b)


def check_alternation(data: Data, load: str, lo: float, hi: float) -> Verdict:
    recs = in_range(data.sweep[load], lo, hi)
    if not recs:
        return _nodata(f"no {load}-load fixed-IC sweep values in [{lo:g}, {hi:g})")
    alt = _alternations(recs)
    model = f"xi in [{lo:g}, {hi:g}), IC (0,0): " + fmt_runs(runs(recs), 12)
    other = []
    for k, v in data.all_modes(load).items():
        w = in_range(v, lo, hi)
        if w:
            other.append((k, _alternations(w), Counter(label(r) for r in w)))
    ev = "; ".join(f"{k}: {a} P1↔chaos alternations ({counter_text(c)})" for k, a, c in other)
    cts = [chaotic_transient(r) for r in recs]
    ev += (f"; from IC (0,0) {sum(1 for c in cts if c)} of {len(recs)} values start with a "
           f"chaotic transient of 100–{max(cts)} periods")
    if alt >= 2:
        return model, REPRODUCED, ev
    quals = [mode_qualifier(k) for k, a, _ in other if a >= 2 and mode_qualifier(k)]
    if alt == 1:
        quals.append(PART_RANGE)
    if quals:
        return model, partly(*quals), ev
    return model, NOT, ev


def check_no_chaos_above(data: Data, load: str, x0: float) -> Verdict:
    if not data.sweep[load]:
        return _nodata(f"no {load}-load fixed-IC sweep")
    res = {}
    for k, v in data.all_modes(load, short=False).items():
        if not v:
            continue
        above = [r for r in v if r["value"] >= x0]
        below = [r for r in v if r["value"] < x0]
        res[k] = (sum(r["class"] == CHAOS for r in above), frac(above, is_class("P1")),
                  sum(r["class"] == CHAOS for r in below))
    ch_above, p1, ch_below = res["fixed IC (0,0)"]
    model = (f"IC (0,0): {ch_above} chaotic xi values ≥ {x0:g}, P1 on {p1 * 100:.0f} % of them; "
             f"{ch_below} chaotic xi values below {x0:g}")
    ev = "; ".join(f"{k}: chaos above {a}, P1 above {b * 100:.0f} %, chaos below {c}"
                   for k, (a, b, c) in res.items() if k != "fixed IC (0,0)")
    if all(a == 0 for a, _, _ in res.values()) and ch_below > 0 and p1 >= 0.9:
        return model, REPRODUCED, ev
    if ch_above == 0:
        why = FIXED_ONLY if any(a for a, _, _ in res.values()) else PART_RANGE
        return model, partly(why), ev + ("; no chaos below either" if ch_below == 0 else "")
    return model, NOT, ev


def influence(records: Sequence[Record]) -> tuple[int, float, str]:
    rs = runs(records)
    dom = Counter(r["class"] for r in records).most_common(1)[0] if records else ("", 0)
    return len(rs) - 1, 1 - dom[1] / max(1, len(records)), dom[0]


def check_influence(data: Data) -> Verdict:
    if not data.sweep["light"] or not data.sweep["heavy"]:
        return _nodata("needs both fixed-IC sweeps")
    li = influence(data.sweep["light"])
    he = influence(data.sweep["heavy"])
    model = (f"class changes along xi: light {li[0]}, heavy {he[0]}; share of xi range outside the"
             f" dominant class: light {li[1] * 100:.0f} % (dominant {li[2]}), heavy "
             f"{he[1] * 100:.0f} % (dominant {he[2]})")
    a, b = li[0] > he[0], li[1] > he[1]
    verdict = REPRODUCED if a and b else (partly(ONE_MEASURE) if a or b else NOT)
    return model, verdict, "both measures computed on the fixed-IC sweeps"


def check_damping_avoids_chaos(data: Data) -> Verdict:
    if not data.sweep["light"] or not data.sweep["heavy"]:
        return _nodata("needs both fixed-IC sweeps")
    parts, okall, okfixed = [], True, True
    for load in ("light", "heavy"):
        for k, v in data.all_modes(load, short=False).items():
            if not v:
                continue
            xc = chaos_end(v)
            top = [r for r in v if r["value"] >= 0.16]
            ch_top = sum(r["class"] == CHAOS for r in top)
            parts.append(f"{load} {k}: last chaos at "
                         + (f"{xc:.4f}" if xc is not None else "none") + f", {ch_top} chaotic "
                         "values for xi ≥ 0.16")
            if ch_top:
                okall = False
                if k == "fixed IC (0,0)":
                    okfixed = False
    model = "; ".join(p for p in parts if "fixed" in p)
    verdict = REPRODUCED if okall else (partly(FIXED_ONLY) if okfixed else NOT)
    return model, verdict, "; ".join(p for p in parts if "fixed" not in p)


# ------------------------------------------------------------------------------------------
#: the paper's figure next to each spot point
SPOT_FIGURES = {("light", 0.05): 4, ("light", 0.11): 5, ("light", 0.113): 6, ("light", 0.16): 7,
                ("heavy", 0.01): 9, ("heavy", 0.021): 10, ("heavy", 0.032): 11,
                ("heavy", 0.16): 12}
BIFURCATION_FIGURES = {"light": 3, "heavy": 8}
ZOOMS = {"light": (0.10, 0.12), "heavy": (0.01, 0.045)}

CLAIMS: list[tuple[str, str, str, Callable[[Data], Verdict]]] = [
    # (id, load, paper's claim, check)
    ("L1", "light", "Light load: complex chaotic motion as xi grows from 0.01 until xi = 0.11.",
     lambda d: check_fraction(d, "light", 0.01, 0.11, is_class(CHAOS), "chaos")),
    ("L2", "light", "Light load: after the chaos the system enters a (2-fold) quasi-periodic "
                    "motion.",
     lambda d: check_after_chaos(d, "light", QP, 2)),
    ("L3", "light", "Light load: then a short 4-fold quasi-periodic window.",
     lambda d: check_window(d, "light", 0.10, 0.12, 4)),
    ("L4", "light", "Light load: as xi increases further, stable 2-fold periodic motion "
                    "(to xi = 0.2).",
     lambda d: check_fraction(d, "light", 0.12, 0.2 + 1e-9, is_class("P2"), "P2")),
    ("L5", "light", "Light load overall: chaos → 2-fold quasi-periodic → 4-fold quasi-periodic → "
                    "2-fold periodic.",
     lambda d: check_sequence(d, "light", [CHAOS, "QP2", "QP4", "P2"])),
    ("L6", "light", "Light load: the largest Lyapunov exponent goes positive → zero → negative.",
     lambda d: check_lyap_pattern(d, "light", ["+", "0", "−"])),
    ("L7", "light", "Light load, xi = 0.05 (Fig. 4): chaos — no periodicity, phase plane fills a "
                    "region, continuous spectrum, dense Poincaré patches.",
     lambda d: check_spot(d, "light", 0.05, "chaos")),
    ("L8", "light", "Light load, xi = 0.11 (Fig. 5): 2-fold quasi-periodic, Poincaré section of "
                    "2 point sets.",
     lambda d: check_spot(d, "light", 0.11, "QP", 2)),
    ("L9", "light", "Light load, xi = 0.113 (Fig. 6): 4-fold quasi-periodic, 4 point sets.",
     lambda d: check_spot(d, "light", 0.113, "QP", 4)),
    ("L10", "light", "Light load, xi = 0.16 (Fig. 7): 2-fold periodic, Poincaré section of 2 "
                     "points.",
     lambda d: check_spot(d, "light", 0.16, "P", 2)),
    ("H1", "heavy", "Heavy load: as xi grows from 0.01 the system first enters a brief chaotic "
                    "motion.",
     lambda d: check_brief_chaos_start(d, "heavy", 0.01, 0.015)),
    ("H2", "heavy", "Heavy load: followed by alternating period-1 and chaotic motion (below "
                    "xi ≈ 0.028).",
     lambda d: check_alternation(d, "heavy", 0.01, 0.028)),
    ("H3", "heavy", "Heavy load: at xi ≈ 0.028 a brief 3-fold quasi-periodic motion.",
     lambda d: check_window(d, "heavy", 0.025, 0.04, 3)),
    ("H4", "heavy", "Heavy load: as xi increases further, period-1 motion that remains stable "
                    "(to 0.2).",
     lambda d: check_fraction(d, "heavy", 0.04, 0.2 + 1e-9, is_class("P1"), "P1")),
    ("H5", "heavy", "Heavy load: the largest Lyapunov exponent goes positive → zero → negative "
                    "→ zero → positive → zero → negative.",
     lambda d: check_lyap_pattern(d, "heavy", ["+", "0", "−", "0", "+", "0", "−"])),
    ("H6", "heavy", "Heavy load, xi = 0.01 (Fig. 9): chaos, dense Poincaré points, continuous "
                    "spectrum.",
     lambda d: check_spot(d, "heavy", 0.01, "chaos")),
    ("H7", "heavy", "Heavy load, xi = 0.021 (Fig. 10): period-1, Poincaré section of 1 point.",
     lambda d: check_spot(d, "heavy", 0.021, "P", 1)),
    ("H8", "heavy", "Heavy load, xi = 0.032 (Fig. 11): 3-fold quasi-periodic, three point sets, "
                    "spectrum with three peaks.",
     lambda d: check_spot(d, "heavy", 0.032, "QP", 3)),
    ("H9", "heavy", "Heavy load, xi = 0.16 (Fig. 12): stable period-1, single point, single "
                    "spectral peak.",
     lambda d: check_spot(d, "heavy", 0.16, "P", 1)),
    ("H10", "heavy", "Conclusion 2: under heavy load chaos/periodic alternation only for "
                     "xi < 0.04; above, stable period-1.",
     lambda d: check_no_chaos_above(d, "heavy", 0.04)),
    ("C1", "both", "The damping ratio influences the dynamics more under light load than under "
                   "heavy load.",
     check_influence),
    ("C2", "both", "Increasing the damping ratio lets the gear system avoid the chaotic zone and "
                   "keep a stable periodic motion.",
     check_damping_avoids_chaos),
]

RULES = """\
Verdict rules (applied by `gearpair/report.py` to the JSON files in this directory). A rule
whose data are missing gives **no data**, never a verdict. "partly" says how the motion was
seen: *only as a transient*, *with another initial condition*, *with continuation*, *with another
phase*, *with the paper's plain RK4*, *as another kind of motion*, *not robust*, *in part of the
range*, *same start and end only*, *one of two measures*, *in the fixed-IC sweep only*.

- **Spot points** (L7–L10, H6–H9). The claimed motion is *chaos*, *Pn* (n-fold periodic) or
  *n-fold quasi-periodic* (class quasi-periodic with n closed invariant curves, QPn).
  **reproduced**: the default run (IC (0, 0), phi = 0, default transient, h = T/200 with contact
  location; the run the four-panel figure shows) shows it, and so do the run with the long
  transient and the run with h = T/800. **partly**: *not robust* when the default run shows it
  but the long-transient or fine-step run does not; *with another initial condition*, *with
  another phase*, *with continuation*, *only as a transient* (short-transient runs) or *with the
  paper's plain RK4* when it shows only there; *only as a transient* also when (chaos) the run
  from (0, 0) is chaotic for at least its first 100 periods before settling; *as another kind of
  motion* when some run has the claimed number of point sets but another kind of motion (e.g.
  P2 for "2-fold quasi-periodic"). **not reproduced**: none of these. |μ|max = exp(λ·n·T) is the
  largest Floquet multiplier modulus of a period-n orbit (near 1: close to a bifurcation, slow
  transients).
- **Regimes** (L1, L4, H4): share of the fixed-IC sweep in the paper's xi range with the claimed
  class: ≥ 90 % reproduced; ≥ 90 % in another mode, or ≥ 50 %, partly; else not reproduced.
- **Windows** (L2, L3, H3): the claimed n-fold quasi-periodic motion (QPn) in the fixed-IC sweep
  in the window reproduces; found only in another mode, or found as periodic Pn, is partly.
- **Sequences** (L5): the sequence of labels (class; QPn for quasi-periodic with n closed curves)
  along xi, runs of ≥ 3 xi values, equal to the paper's reproduces; equal in another mode, or the
  same first and last label, is partly. **Lyapunov sign patterns** (L6, H5): runs of ≥ 2 xi
  values; "0" means |λ| ≤ max(0.002, 3 standard errors); equal reproduces, same first and last
  sign partly.
- **H1**: chaos on ≥ 50 % of xi in [0.01, 0.015) reproduces; chaos only in other modes, phases,
  short transients or as a chaotic transient is partly. **H2**: ≥ 2 alternations P1 ↔ chaos
  below 0.028 reproduces, one (or ≥ 2 in another mode) partly. **H10**: no chaos at xi ≥ 0.04 in
  any mode, chaos below, P1 on ≥ 90 % above: reproduced; no chaos above in the fixed-IC sweep
  only: partly.
- **C1**: more class changes *and* a larger share outside the dominant class under light load:
  reproduced; one of the two: partly. **C2**: no chaos at xi ≥ 0.16 in every mode of both loads:
  reproduced; in the fixed-IC sweeps only: partly.
- Classification thresholds are those of `gearpair/classify.py` and are the same for every point.
"""


def evaluate(data: Data) -> list[ClaimRow]:
    """(id, claim, model, verdict, evidence) for every claim."""
    rows = []
    for cid, _, text, check in CLAIMS:
        try:
            model, verdict, ev = check(data)
        except Exception as e:  # a bug in a rule must show, not hide a row
            model, verdict, ev = "n/a", FAILED, f"check failed: {e!r}"
        rows.append((cid, text, model, verdict, ev))
    return rows


# ------------------------------------------------------------------------------------------
def transient_section(data: Data) -> str:
    lines = []
    for load in ("light", "heavy"):
        recs = data.sweep[load]
        st = [r["settle_periods"] for r in recs if r.get("settle_periods") is not None]
        if not st:
            continue
        worst = max(recs, key=lambda r: r.get("settle_periods") or -1)
        given = recs[0].get("transient_max")
        full = int(recs[0]["transient"] if given is None else given)
        used = [r["transient"] for r in recs]
        lines.append(f"- {load}: periodic points settle (all later n-returns within the return "
                     f"tolerance) after a median of {int(np.median(st))} periods, 90 % within "
                     f"{int(np.percentile(st, 90))}, the slowest {worst['settle_periods']} at "
                     f"xi = {worst['value']:.4f} ({worst['class']}); transient up to "
                     f"{full} periods ("
                     + (f"{full / max(1, worst['settle_periods']):.1f}× the slowest)"
                        if worst['settle_periods'] else "none needed")
                     + (f", ended early once the orbit repeated to 1e-6 of its size: a median "
                        f"of {int(np.median(used))} used" if min(used) < full else "") + ".")
        un = [r["value"] for r in recs if r["class"] == "unresolved"]
        if un:
            lines.append(f"  {len(un)} point(s) unresolved (no period ≤ 64 closes, λ < 0): "
                         + ", ".join(f"{u:.4f}" for u in un[:12]))
        sp = data.spots[load]
        for xi, ev in sp.items():
            by: dict[str, list[Record]] = {}
            for r in ev["runs"]:
                by.setdefault(r["tag"], []).append(r)
            line = [f"{r['transient']} → {r['class']}" for r in by.get("short", [])]
            line += [f"{r['transient']} → {r['class']}" for r in by.get("default", [])]
            line += [f"{r['transient']} → {r['class']}" for r in by.get("long", [])]
            lines.append(f"  - xi = {xi}: transient periods → class: " + ", ".join(line))
    return "\n".join(lines)


def coexistence_section(data: Data) -> str:
    lines = []
    for load in ("light", "heavy"):
        recs = data.ics[load]
        if not recs:
            continue
        classes: dict[float, list[str]] = {}
        for r in recs:
            classes.setdefault(round(r["value"], 10), []).append(r["class"])
        multi = {k: v for k, v in classes.items() if len(set(v)) > 1}
        lines.append(f"- {load}: at {len(multi)} of {len(classes)} xi values the "
                     f"{len(next(iter(classes.values())))} initial conditions end on different "
                     "attractors/classes.")
        if multi:
            ex = sorted(multi)[:8]
            lines.append("  e.g. " + "; ".join(f"xi = {k:.4f}: {counter_text(Counter(multi[k]))}"
                                               for k in ex))
        fixed = {round(r["value"], 10): r["class"] for r in data.sweep[load]}
        ph = data.phases[load]
        if ph:
            phis = sorted({r["params"]["phi"] for r in ph})
            for phi in phis:
                rr = [r for r in ph if r["params"]["phi"] == phi]
                same = sum(1 for r in rr if fixed.get(round(r["value"], 10)) == r["class"])
                comparable = sum(1 for r in rr if round(r["value"], 10) in fixed)
                lines.append(f"  phi = {phi:.4f}: " + " → ".join(regime_sequence(rr))
                             + (f" (same class as phi = 0 at {same} of {comparable} common xi)"
                                if comparable else ""))
        for d in ("up", "down"):
            c = data.cont[load][d]
            if c:
                same = sum(1 for r in c if fixed.get(round(r["value"], 10)) == r["class"])
                lines.append(f"  continuation {d}: " + " → ".join(regime_sequence(c))
                             + f" (same class as the fixed-IC sweep at {same} of {len(c)} xi)")
    return "\n".join(lines)


def observations_section(data: Data) -> str:
    """Facts measured across the runs, as sentences (all numbers from the data)."""
    lines = []
    # 1. solver: default vs fine step vs plain RK4 at the spot points
    diff, total = [], 0
    for load in ("light", "heavy"):
        for xi, ev in data.spots[load].items():
            by = {r["tag"]: r for r in ev["runs"] if r["tag"] in
                  ("default", "fine", "plain_rk4", "plain_rk4_fine", "long")}
            total += 1
            cl = {k: r["class"] for k, r in by.items()}
            if len(set(cl.values())) > 1:
                diff.append(f"{load} xi = {xi}: " + ", ".join(f"{k} {v}" for k, v in cl.items()))
    lines.append(f"- Solver: at {total - len(diff)} of {total} spot points the class is the same "
                 "with h = T/200 and T/800, with and without contact location, and with the long "
                 "transient" + (". Differences: " + "; ".join(diff) if diff else "."))
    # 2. Lyapunov sanity for periodic orbits: lambda_max in [-xi, 0)
    bad, n_per = [], 0
    for load in ("light", "heavy"):
        for r in data.sweep[load]:
            if r.get("period"):
                n_per += 1
                xi = r["params"]["xi"]
                if not (-xi - 2e-3 <= r["lyapunov"] < 2e-3):
                    bad.append(f"{load} {xi:.4f} {r['class']} λ = {r['lyapunov']:+.4f}")
    lines.append(f"- Lyapunov sanity: the two exponents sum to −2·xi, so a periodic orbit has "
                 f"−xi ≤ λmax < 0. {n_per - len(bad)} of {n_per} periodic sweep points satisfy "
                 "this within 0.002" + (": exceptions " + "; ".join(bad[:10]) if bad else "."))
    # 3. chaotic transients
    for load in ("light", "heavy"):
        recs = [r for r in data.sweep[load] if r["class"] != CHAOS]
        cts = [(chaotic_transient(r), r) for r in recs]
        cts = [(c, r) for c, r in cts if c]
        if cts:
            c, r = max(cts, key=lambda cr: cr[0])
            lines.append(f"- {load}: {len(cts)} non-chaotic sweep points start from (0, 0) with "
                         f"a chaotic transient of ≥ 100 periods; the longest, {c} periods, at "
                         f"xi = {r['value']:.4f} (then {r['class']}). With only "
                         f"{data.short[load][0]['transient'] if data.short[load] else '?'} "
                         "transient periods such points look chaotic.")
        sh = data.short[load]
        if sh:
            agree = sum(1 for a, b in zip(srt(sh), srt(data.sweep[load])) if a["class"] ==
                        b["class"])
            lines.append(f"  Short-transient sweep ({sh[0]['transient']} + {sh[0]['keep']} "
                         f"periods) agrees with the long one at {agree} of {len(sh)} xi values; "
                         "its regimes: " + fmt_runs(runs(sh), 25))
    # 4. continuation hysteresis
    for load in ("light", "heavy"):
        up, down = data.cont[load]["up"], data.cont[load]["down"]
        if up and down:
            u = {round(r["value"], 10): r["class"] for r in up}
            dd = {round(r["value"], 10): r["class"] for r in down}
            hyst = sorted(k for k in u if k in dd and u[k] != dd[k])
            if hyst:
                lines.append(f"- {load}: continuation up and down end on different classes at "
                             f"{len(hyst)} xi values between {hyst[0]:.4f} and {hyst[-1]:.4f} "
                             "(coexisting attractors / hysteresis).")
            else:
                lines.append(f"- {load}: continuation up and down agree at every xi.")
    return "\n".join(lines)


def _img(fn: str, width: int | None = None, alt: str = "") -> str:
    w = f' width="{width}"' if width else ""
    return f'<img src="{fn}"{w} alt="{alt or fn}">'


def figures_section(data: Data, rows: Sequence[ClaimRow]) -> list[str]:
    """The model's figures next to the paper's figure numbers, with the verdicts of the claims
    they illustrate."""
    out = data.out or "."
    verdict = {cid: v for cid, _, _, v, _ in rows}
    def exists(fn: str) -> bool:
        return os.path.exists(os.path.join(out, fn))

    md = []
    info = data.info
    for load in ("light", "heavy"):
        fig = BIFURCATION_FIGURES[load]
        fh = 0.3 if load == "light" else 0.1
        ids = [c for c, ld, t, _ in CLAIMS if ld == load and "(Fig." not in t]
        md += [f"### Fig. {fig} — {load} load (Fh = {fh}): bifurcation diagram and largest "
               "Lyapunov exponent over xi", "",
               "Claims: " + ", ".join(f"{c} **{verdict.get(c, '?')}**" for c in ids), ""]
        fn, zf = f"bifurcation-{load}.png", f"bifurcation-{load}-zoom.png"
        if exists(fn):
            lo, hi = ZOOMS[load]
            md += [f"{_img(fn, 440)} {_img(zf, 440) if exists(zf) else ''}", "",
                   f"*Left: {info.get('n_xi', '?')} values of xi, each from IC (0, 0) with "
                   f"{info.get('transient', '?')} transient and {info.get('keep', '?')} kept "
                   f"periods; points coloured by class. Right: the same run, xi in "
                   f"[{lo:g}, {hi:g}].*", ""]
        else:
            md += ["(figure missing: no sweep data)", ""]
        spots = [(xi, ev) for xi, ev in data.spots[load].items()]
        if spots:
            nums = ", ".join(str(SPOT_FIGURES.get((load, float(x)), "?")) for x, _ in spots)
            md += [f"### Figs. {nums} — {load} load, four panels at the paper's xi values", "",
                   "| " + " | ".join(f"Fig. {SPOT_FIGURES.get((load, float(x)), '?')}: xi = {x}"
                                     for x, _ in spots) + " |",
                   "|" + "---|" * len(spots)]
            cells, verdicts = [], []
            for x, ev in spots:
                fn = f"point-{load}-xi{x}.png"
                cells.append(_img(fn, 220) if exists(fn) else "(missing)")
                cid = next((c for c, ld, t, _ in CLAIMS if ld == load and f"xi = {x} (" in t),
                           None)
                verdicts.append(f"{cid}: paper {_claimed(cid)}; model **{ev['point']['class']}"
                                f"**; {verdict.get(cid, '?')}" if cid else ev["point"]["class"])
            md += ["| " + " | ".join(cells) + " |", "| " + " | ".join(verdicts) + " |", ""]
            md += [f"*IC (0, 0), phi = 0, {info.get('transient', '?')} transient periods, then "
                   f"{info.get('spot_keep', 1024)} kept periods: (A) time history, (B) phase "
                   "portrait, (C) spectrum of x, (D) Poincaré section; the claims table uses this "
                   "same run.*", ""]
    return md


def _claimed(cid: str) -> str:
    text = next(t for c, _, t, _ in CLAIMS if c == cid)
    return text.split(":", 1)[1].split(",")[0].split("—")[0].strip().rstrip(".")


def write_report(out: str, written: Mapping[str, Result] | None = None) -> list[ClaimRow]:
    """``out``/REPRODUCTION.md from the results in ``out`` (``written``: see :class:`Data`);
    returns the claims' rows."""
    data = Data(out, written)
    info = data.info
    rows = evaluate(data)
    counts = Counter(base(v) for _, _, _, v, _ in rows)
    def esc(text: object) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    t = info.get("timing_seconds", {})
    md = ["# Reproduction of Wang, Shan & Chen (2022), results section, with the GearPair FMU",
          "",
          "Generated by `gearpair reproduce` (`./scripts/reproduce`) from the measured data in "
          "this directory; every number and verdict below is computed from the JSON files by "
          "`scripts/gearpair/report.py` (rules in the collapsed sections at the end).",
          "",
          f"**Verdicts: {counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, "
          f"{counts[NOT]} not reproduced, {counts[NODATA]} no data"
          + (f", {counts[FAILED]} check failed" if counts[FAILED] else "")
          + f" (of {len(rows)} claims).**",
          "",
          f"Setup: eq. 17 of the paper integrated by the FMU (RK4, h = T/200, contact crossings "
          f"located); light load Fh = 0.3, heavy Fh = 0.1, Fm = 0.1, eps = 0.1, b = 0.5, "
          f"omega = 1, phi = 0; {info.get('n_xi', '?')} xi values in [0.01, 0.2], IC (0, 0), "
          f"{info.get('transient', '?')} transient + {info.get('keep', '?')} kept periods; "
          f"continuation, {len(info.get('sweep_ics', []))} initial conditions, phases and spot "
          f"points as detailed below. Run time {t.get('total', '?')} s on "
          f"{info.get('machine', '?')} ({info.get('workers', '?')} workers).",
          "",
          "## Claims at a glance", "",
          "| # | the paper | the model | verdict |", "|---|---|---|---|"]
    for cid, text, model, verdict, _ in rows:
        short = model if len(model) <= 110 else model[:107].rsplit(" ", 1)[0] + " …"
        md.append(f"| {cid} | {esc(text)} | {esc(short)} | **{esc(verdict)}** |")
    md += ["", "## The paper's figures next to the model's", ""]
    md += figures_section(data, rows)
    md += ["## Observations", "", observations_section(data), ""]
    md += ["## Details", "",
           "<details><summary>Evidence per claim (the full table)</summary>", "",
           "| # | claim of the paper | what the model does | verdict | evidence |",
           "|---|---|---|---|---|"]
    for cid, text, model, verdict, ev in rows:
        md.append(f"| {cid} | {esc(text)} | {esc(model)} | **{esc(verdict)}** | {esc(ev)} |")
    md += ["", "</details>", "",
           "<details><summary>Verdict rules</summary>", "", RULES, "</details>", "",
           "<details><summary>Setup in full</summary>", "", setup_section(info), "",
           "</details>", "",
           "<details><summary>Regimes measured (every sweep)</summary>", ""]
    for load in ("light", "heavy"):
        for k, v in data.all_modes(load).items():
            if v:
                md.append(f"- {load}, {k}: " + fmt_runs(runs(v), 60))
    md += ["", "</details>", "",
           "<details><summary>Transients</summary>", "", transient_section(data), "",
           "</details>", "",
           "<details><summary>Coexisting attractors, phase and continuation</summary>", "",
           coexistence_section(data), "", "</details>", "",
           "<details><summary>All figures</summary>", ""]
    md += figure_list(data)
    md += ["", "</details>", ""]
    with open(os.path.join(out, "REPRODUCTION.md"), "w") as f:
        f.write("\n".join(md))
    return rows


def setup_section(info: Mapping[str, Any]) -> str:
    t = info.get("timing_seconds", {})
    return "\n".join([
        "- Model: eq. 17 of the paper, integrated by the FMU with RK4, h = T/200, contact "
        "crossings x = ±b located (default) — the solver the paper calls Runge–Kutta.",
        "- Light load Fh = 0.3, heavy load Fh = 0.1; Fm = 0.1, eps = 0.1, b = 0.5, omega = 1, "
        "phi = 0 unless stated.",
        f"- Sweeps: {info.get('n_xi', '?')} values of xi in [0.01, 0.2], initial condition "
        f"(0, 0), {info.get('transient', '?')} transient + {info.get('keep', '?')} kept mesh "
        f"periods per value; continuation up and down ({info.get('transient_cont', '?')} "
        f"periods after each step, state carried); {len(info.get('sweep_ics', []))} initial "
        f"conditions and phases phi = π/2, π, 3π/2 on {info.get('n_xi_extra', '?')} values; a "
        f"short-transient sweep {info.get('short_sweep', '?')} (transient, kept) for comparison.",
        f"- Spot points: the default run (IC (0, 0), {info.get('transient', '?')} transient, "
        f"1024 kept periods, the four-panel figure's run), 25 initial conditions in [−2, 2]², "
        f"phi = k·π/4, transients {info.get('short_transients', '?')} and "
        f"{info.get('long_transient', '?')}, h = T/{info.get('fine_steps', '?')}, and the "
        "paper's plain RK4 (no contact location).",
        "- Classification (`gearpair/classify.py`): period-n if all n-returns of the kept "
        "Poincaré points close within 1e-3 of the attractor size (n ≤ 64); otherwise chaos if "
        "λ > max(0.002, 3 s.e.); quasi-periodic only if |λ| is below that *and* the points lie "
        "on n closed invariant curves (ordered by angle around their centroid they form a closed "
        "curve with small gaps, and the return map keeps their cyclic order); else unresolved.",
        f"- Machine: {info.get('machine', '?')}, {info.get('workers', '?')} worker processes; "
        f"total run time {t.get('total', '?')} s (the studies run together; each was done "
        "after: " + ", ".join(f"{k} {v} s" for k, v in t.items() if k != "total") + ")."])


def figure_list(data: Data) -> list[str]:
    out = data.out or "."
    md = []
    for load in ("light", "heavy"):
        lo, hi = ZOOMS[load]
        for suffix, what in (("", "fixed IC (0, 0)"), ("-zoom", f"fixed IC, xi in [{lo:g}, "
                                                               f"{hi:g}]"),
                             ("-continuation", "continuation up and down vs fixed IC"),
                             ("-short", "short transient (comparison only)"),
                             ("-ics", "9 initial conditions"), ("-phases", "phases")):
            fn = f"bifurcation-{load}{suffix}.png"
            if os.path.exists(os.path.join(out, fn)):
                md.append(f"- [{fn}]({fn}): {load} load, {what}")
        for xi, ev in data.spots[load].items():
            fn = f"point-{load}-xi{xi}.png"
            if os.path.exists(os.path.join(out, fn)):
                md.append(f"- [{fn}]({fn}): {load} load, xi = {xi}, four panels "
                          f"({ev['point']['class']})")
            for x in ev.get("extra_figures", []):
                md.append(f"  - [{x['file']}]({x['file']}): same xi, {x['what']} "
                          f"({x['class']})")
    return md

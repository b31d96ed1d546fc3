"""REPRODUCTION.md from the measured data in a results directory.

Every claim of the paper's results section is one row. The verdict of each row is computed here
from the JSON files by the rule written next to the claim (see ``RULES`` in the generated file);
no verdict is written by hand. The rules compare the model's classes with the paper's words:
"chaos", "n-fold periodic" (Pn), "n-fold quasi-periodic" (quasi-periodic with n closed curves in
the Poincaré section, i.e. n clusters).
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter

import numpy as np

from .classify import CHAOS, LYAP_CHAOS, QP, class_order

REPRODUCED, PARTLY, NOT = "reproduced", "partly", "not reproduced"


# ------------------------------------------------------------------------------------------
# helpers on records
def _load(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def srt(records):
    return sorted(records, key=lambda r: r["value"])


def by_value(records):
    """[(value, label)] with one label per parameter value; where several records share a value
    (several initial conditions) the label joins their distinct classes, e.g. "P1/P3"."""
    groups: dict = {}
    for r in records:
        groups.setdefault(round(r["value"], 12), []).append(r["class"])
    return [(v, "/".join(sorted(set(c), key=class_order))) for v, c in sorted(groups.items())]


def runs(records):
    """Consecutive runs of one label along the parameter: [(label, lo, hi, n values)]."""
    out = []
    for value, label in by_value(records):
        if out and out[-1][0] == label:
            c, lo, _, n = out[-1]
            out[-1] = (c, lo, value, n + 1)
        else:
            out.append((label, value, value, 1))
    return out


def fmt_runs(rs, limit=40):
    parts = []
    for c, lo, hi, n in rs[:limit]:
        parts.append(f"{c} {lo:.4f}" + (f"–{hi:.4f}" if n > 1 else "") + f" ({n})")
    if len(rs) > limit:
        parts.append(f"… {len(rs) - limit} more runs")
    return ", ".join(parts)


def in_range(records, lo, hi):
    return [r for r in srt(records) if lo - 1e-12 <= r["value"] < hi - 1e-12]


def frac(records, pred):
    return (sum(1 for r in records if pred(r)) / len(records)) if records else float("nan")


def is_class(cls):
    return lambda r: r["class"] == cls


def is_qp(n=None):
    return lambda r: r["class"] == QP and (n is None or r["clusters"] == n)


def nearest(records, value):
    if not records:
        return None
    return min(records, key=lambda r: abs(r["value"] - value))


def sign(r):
    band = max(LYAP_CHAOS, 3 * r.get("lyapunov_stderr", 0.0))
    lam = r["lyapunov"]
    return "+" if lam > band else ("−" if lam < -band else "0")


def collapse(seq, min_len=1):
    """Collapse runs of equal symbols; drop runs shorter than min_len (then re-collapse)."""
    rs = []
    for s in seq:
        if rs and rs[-1][0] == s:
            rs[-1][1] += 1
        else:
            rs.append([s, 1])
    rs = [r for r in rs if r[1] >= min_len]
    out = []
    for s, n in rs:
        if out and out[-1][0] == s:
            out[-1][1] += n
        else:
            out.append([s, n])
    return out


def counter_text(c: Counter):
    return ", ".join(f"{k} ×{v}" for k, v in sorted(c.items(), key=lambda kv: class_order(kv[0])))


def multiplier(r):
    """Largest Floquet multiplier modulus of a period-n record, exp(lambda n T), T = 2 pi/omega."""
    if not r.get("period"):
        return None
    T = 2 * math.pi / r["params"].get("omega", 1.0)
    return math.exp(r["lyapunov"] * r["period"] * T)


def chaotic_transient(r):
    """Periods of chaotic transient: leading 100-period blocks with a clearly positive exponent."""
    k = 0
    for lam in r.get("early_lyapunov", []):
        if lam > 3 * LYAP_CHAOS:
            k += 1
        else:
            break
    return 100 * k


def desc(r, se=False):
    """Short description of a record: class, exponent (± its standard error), multiplier."""
    if r is None:
        return "n/a"
    s = f"{r['class']}"
    if r["class"] == QP:
        s += f" ({r['clusters']} curve{'s' if r['clusters'] != 1 else ''})"
    s += f", λ = {r['lyapunov']:+.4f}"
    if se:
        s += f" ± {r.get('lyapunov_stderr', 0.0):.4f}"
    mu = multiplier(r)
    if mu is not None:
        s += f", |μ|max = {mu:.3f}"
    return s


# ------------------------------------------------------------------------------------------
class Data:
    def __init__(self, out):
        self.out = out
        self.info = _load(os.path.join(out, "run-info.json")) or {}
        self.sweep, self.cont, self.ics, self.phases, self.spots = {}, {}, {}, {}, {}
        self.short = {}
        for load in ("light", "heavy"):
            s = _load(os.path.join(out, f"sweep-{load}.json"))
            self.sweep[load] = s["records"] if s else []
            c = _load(os.path.join(out, f"sweep-{load}-continuation.json"))
            self.cont[load] = {"up": [r for r in c["records"] if r["mode"] == "up"],
                               "down": [r for r in c["records"] if r["mode"] == "down"]} \
                if c else {"up": [], "down": []}
            m = _load(os.path.join(out, f"sweep-{load}-ics.json"))
            self.ics[load] = m["records"] if m else []
            p = _load(os.path.join(out, f"sweep-{load}-phases.json"))
            self.phases[load] = p["records"] if p else []
            sp = _load(os.path.join(out, f"spots-{load}.json"))
            self.spots[load] = sp["spots"] if sp else {}
            q = _load(os.path.join(out, f"sweep-{load}-short.json"))
            self.short[load] = q["records"] if q else []

    def all_modes(self, load, short=True):
        """label -> records for every sweep of that load with phi = 0 (the short-transient sweep
        only with short=True: it is evidence for claims, never the model's answer)."""
        d = {"fixed IC (0,0)": self.sweep[load], "continuation up": self.cont[load]["up"],
             "continuation down": self.cont[load]["down"]}
        if self.ics[load]:
            d["9 initial conditions"] = self.ics[load]
        if short and self.short[load]:
            d[f"short transient ({self.short[load][0]['transient']} periods)"] = self.short[load]
        return d


# ------------------------------------------------------------------------------------------
# spot-point claims
def spot_match(kind, n):
    """(full predicate, partial predicate) for a claimed motion at a spot point."""
    if kind == "chaos":
        return is_class(CHAOS), (lambda r: False)
    if kind == "P":
        return is_class(f"P{n}"), is_qp(n)
    if kind == "QP":
        return is_qp(n), (lambda r: r["class"] == f"P{n}" or r["class"] == QP)
    raise ValueError(kind)


def check_spot(data: Data, load, xi, kind, n=None):
    sp = data.spots[load].get(f"{xi:g}")
    if sp is None:
        return "n/a", NOT, "spot point not computed"
    full, part = spot_match(kind, n)
    by = {}
    for r in sp["runs"]:
        by.setdefault(r["tag"], []).append(r)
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
    ev = [f"IC (0,0), {d['transient']} transient periods: {desc(d, se=True)}"
          f", {d['clusters']} cluster(s)"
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
                  + counter_text(Counter(r["class"] for r in ics)))
    if ph:
        ev.append("phase phi = k·π/4, k = 0..7: "
                  + ", ".join(f"{r['class']}" for r in sorted(ph, key=lambda r:
                                                                r["params"]["phi"])))
    if cu is not None:
        ev.append(f"continuation up at xi = {cu['value']:.4f}: {desc(cu)}; down at "
                  f"{cd['value']:.4f}: {desc(cd)}")
    peaks = sp["point"].get("spectral_peaks")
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
        verdict = REPRODUCED
        extra = [k for k, rs in others.items() if rs and not all(full(r) for r in rs)]
        if extra:
            ev.append("other attractors or answers with " + ", ".join(extra))
    elif full(d):
        verdict = PARTLY
        ev.append("the claimed motion at IC (0,0) does not survive a longer transient or a "
                  "finer step")
    else:
        found = [k for k, rs in others.items() if any(full(r) for r in rs)]
        near = [k for k, rs in {"the default run": robust, **others}.items()
                if any(part(r) for r in rs)]
        if found:
            verdict = PARTLY
            ev.append("the claimed motion appears only with " + ", ".join(found))
        elif kind == "chaos" and ct >= 100:
            verdict = PARTLY
            ev.append(f"chaos only as a transient of about {ct} periods before the attractor")
        elif near:
            verdict = PARTLY
            ev.append("the claimed number of point sets appears, but as another kind of motion "
                      "(" + ", ".join(sorted({r["class"] for r in every if part(r)},
                                             key=class_order)) + "), with " + ", ".join(near))
        else:
            verdict = NOT
    return model, verdict, "; ".join(ev)


# ------------------------------------------------------------------------------------------
# regime claims
def check_fraction(data, load, lo, hi, pred, label, hi_ok=0.9, part_ok=0.5):
    recs = in_range(data.sweep[load], lo, hi)
    f = frac(recs, pred)
    modes = data.all_modes(load)
    fr = {k: frac(in_range(v, lo, hi), pred) for k, v in modes.items() if v}
    model = (f"{label}: {f * 100:.0f} % of {len(recs)} xi values in [{lo:g}, {hi:g}); regimes: "
             + fmt_runs(runs(recs), 12))
    ev = "fraction by mode: " + ", ".join(f"{k} {v * 100:.0f} %" for k, v in fr.items())
    verdict = REPRODUCED if f >= hi_ok else (PARTLY if f >= part_ok else NOT)
    if verdict != REPRODUCED and any(v >= hi_ok for v in fr.values()):
        verdict = PARTLY
    return model, verdict, ev


def chaos_end(records):
    ch = [r["value"] for r in records if r["class"] == CHAOS]
    return max(ch) if ch else None


def check_after_chaos(data, load, want, n, window=0.01):
    """Is there a 'want' (QP) n-fold regime within `window` after the end of the chaotic region?"""
    res = {}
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
    partial = lambda r: r["class"] == f"P{n}" or r["class"] == QP  # noqa: E731
    ev = "; ".join(f"{k}: chaos ends {v[0]:.4f}, then " + fmt_runs(runs(v[1]), 6)
                   for k, v in res.items() if v[0] is not None and k != "fixed IC (0,0)")
    if any(full(r) for r in after):
        return model, REPRODUCED, ev
    where = [f"{k} at xi = " + ", ".join(f"{r['value']:.4f}" for r in v[1] if full(r))
             for k, v in res.items() if any(full(r) for r in v[1])]
    if where:
        return model, PARTLY, ev + f"; {n}-fold quasi-periodic only in another mode: " + \
            "; ".join(where)
    if any(partial(r) for r in after):
        return model, PARTLY, ev + (f"; the {n}-fold structure is there but as periodic motion "
                                    "(or quasi-periodic with another number of curves)")
    return model, NOT, ev


def check_window(data, load, lo, hi, n, kind="QP"):
    """A brief n-fold quasi-periodic window in [lo, hi]: QP-n reproduces; Pn partly."""
    full = is_qp(n)
    partial = is_class(f"P{n}")
    found = {}
    for k, recs in data.all_modes(load).items():
        w = in_range(recs, lo, hi)
        if w:
            found[k] = w
    fixed = found.get("fixed IC (0,0)", [])
    model = f"xi in [{lo:g}, {hi:g}], IC (0,0): " + fmt_runs(runs(fixed), 12)
    ev = "; ".join(f"{k}: " + fmt_runs(runs(v), 8) for k, v in found.items()
                   if k != "fixed IC (0,0)")
    if any(full(r) for r in fixed):
        return model, REPRODUCED, ev
    where = [f"{k} at xi = " + ", ".join(f"{r['value']:.4f}" for r in v if full(r))
             for k, v in found.items() if any(full(r) for r in v)]
    if where:
        return model, PARTLY, ev + f"; {n}-fold quasi-periodic only in another mode: " + \
            "; ".join(where)
    if any(partial(r) for v in found.values() for r in v):
        ps = [r["value"] for r in fixed if partial(r)]
        span = f" (IC (0,0): P{n} at {len(ps)} xi values, {min(ps):.4f}–{max(ps):.4f})" if ps \
            else ""
        return model, PARTLY, ev + f"; an {n}-fold window exists but it is periodic (P{n})" + span
    return model, NOT, ev


def regime_sequence(records, min_len=3):
    return [s for s, _ in collapse([lab for _, lab in by_value(records)], min_len)]


def check_sequence(data, load, want):
    seq = regime_sequence(data.sweep[load])
    model = " → ".join(seq) + " (runs of ≥ 3 xi values)"
    ev = "; ".join(f"{k}: " + " → ".join(regime_sequence(v)) for k, v in
                   data.all_modes(load).items() if v and k != "fixed IC (0,0)")
    canon = lambda s: s  # noqa: E731
    if [canon(s) for s in seq] == want:
        return model, REPRODUCED, ev
    if seq and seq[0] == want[0] and seq[-1] == want[-1]:
        return model, PARTLY, ev + "; same start and end, different intermediate regimes"
    return model, NOT, ev


def lyap_pattern(records, min_len=2):
    return [s for s, _ in collapse([sign(r) for r in srt(records)], min_len)]


def check_lyap_pattern(data, load, want):
    pat = lyap_pattern(data.sweep[load])
    recs = srt(data.sweep[load])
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
        return model, PARTLY, ev
    return model, NOT, ev


def check_brief_chaos_start(data, load, lo, hi):
    recs = in_range(data.sweep[load], lo, hi)
    f = frac(recs, is_class(CHAOS))
    model = f"xi in [{lo:g}, {hi:g}), IC (0,0): " + fmt_runs(runs(recs), 8)
    other = {}
    for k, v in data.all_modes(load).items():
        if k != "fixed IC (0,0)":
            other[k] = frac(in_range(v, lo, hi), is_class(CHAOS))
    ph = in_range(data.phases[load], lo, hi)
    if ph:
        other["phases pi/2, pi, 3pi/2"] = frac(ph, is_class(CHAOS))
    ev = "chaos fraction by mode: " + ", ".join(f"{k} {v * 100:.0f} %" for k, v in other.items())
    sp = data.spots[load].get(f"{lo:g}")
    if sp:
        sh = [r for r in sp["runs"] if r["tag"] == "short"]
        ev += "; at xi = %g with short transients: " % lo + ", ".join(
            f"{r['transient']} periods → {r['class']}" for r in sh)
    cts = [chaotic_transient(r) for r in recs]
    if recs:
        ev += (f"; from IC (0,0) {sum(1 for c in cts if c)} of {len(recs)} values start with a "
               f"chaotic transient (up to {max(cts)} periods)")
    if f >= 0.5:
        return model, REPRODUCED, ev
    if any(v > 0 for v in other.values()) or any(cts) or (sp and any(
            r["class"] == CHAOS for r in sp["runs"])):
        return model, PARTLY, ev + "; chaos only with other phases, as a transient or with a " \
                                   "short transient"
    return model, NOT, ev


def check_alternation(data, load, lo, hi):
    recs = in_range(data.sweep[load], lo, hi)
    seq = [s for s, _ in collapse([lab for _, lab in by_value(recs)]) if s in ("P1", CHAOS)]
    alt = sum(1 for a, b in zip(seq, seq[1:]) if a != b)
    model = f"xi in [{lo:g}, {hi:g}), IC (0,0): " + fmt_runs(runs(recs), 12)
    other = []
    for k, v in data.all_modes(load).items():
        w = in_range(v, lo, hi)
        s = [x for x, _ in collapse([lab for _, lab in by_value(w)]) if x in ("P1", CHAOS)]
        a = sum(1 for p, q in zip(s, s[1:]) if p != q)
        other.append((k, a, Counter(r["class"] for r in w)))
    ev = "; ".join(f"{k}: {a} P1↔chaos alternations ({counter_text(c)})" for k, a, c in other)
    cts = [chaotic_transient(r) for r in recs]
    if recs:
        ev += (f"; from IC (0,0) {sum(1 for c in cts if c)} of {len(recs)} values start with a "
               f"chaotic transient of 100–{max(cts)} periods")
    if alt >= 2:
        return model, REPRODUCED, ev
    if any(a >= 2 for _, a, _ in other) or alt == 1:
        return model, PARTLY, ev
    return model, NOT, ev


def check_no_chaos_above(data, load, x0):
    res = {}
    for k, v in data.all_modes(load, short=False).items():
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
        return model, PARTLY, ev
    return model, NOT, ev


def influence(records):
    rs = runs(records)
    dom = Counter(r["class"] for r in records).most_common(1)[0] if records else ("", 0)
    return len(rs) - 1, 1 - dom[1] / max(1, len(records)), dom[0]


def check_influence(data):
    li = influence(data.sweep["light"])
    he = influence(data.sweep["heavy"])
    model = (f"class changes along xi: light {li[0]}, heavy {he[0]}; share of xi range outside the"
             f" dominant class: light {li[1] * 100:.0f} % (dominant {li[2]}), heavy "
             f"{he[1] * 100:.0f} % (dominant {he[2]})")
    a, b = li[0] > he[0], li[1] > he[1]
    verdict = REPRODUCED if a and b else (PARTLY if a or b else NOT)
    return model, verdict, "both measures computed on the fixed-IC sweeps"


def check_damping_avoids_chaos(data):
    parts, okall, okfixed = [], True, True
    for load in ("light", "heavy"):
        for k, v in data.all_modes(load, short=False).items():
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
    verdict = REPRODUCED if okall else (PARTLY if okfixed else NOT)
    return model, verdict, "; ".join(p for p in parts if "fixed" not in p)


# ------------------------------------------------------------------------------------------
CLAIMS = [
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
     lambda d: check_sequence(d, "light", [CHAOS, QP, QP, "P2"])),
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
Verdict rules (applied by `gearpair/report.py` to the JSON files in this directory):

- **Spot points** (L7–L10, H6–H9). The claimed motion is *chaos*, *Pn* (n-fold periodic) or
  *n-fold quasi-periodic* (class quasi-periodic with n clusters). **reproduced**: the default run
  (IC (0, 0), phi = 0, default transient, h = T/200 with contact location) shows it, and so do the
  run with the long transient and the run with h = T/800. **partly**: the default run shows it but
  the long-transient or fine-step run does not; or it shows only with another initial condition,
  another phase, continuation, a short transient or the paper's plain RK4; or (chaos) the run from
  (0, 0) is chaotic only during a transient of at least 100 periods; or some run has the claimed
  number of point sets but another kind of motion (e.g. P2 for "2-fold quasi-periodic").
  **not reproduced**: none of these. |μ|max = exp(λ·n·T) is the largest Floquet multiplier modulus
  of a period-n orbit (near 1: close to a bifurcation, slow transients).
- **Regimes** (L1, L4, H4): share of the fixed-IC sweep in the paper's xi range with the claimed
  class: ≥ 90 % reproduced, ≥ 50 % partly (or ≥ 90 % in another mode), else not reproduced.
- **Windows** (L2, L3, H3): the claimed n-fold quasi-periodic motion in the fixed-IC sweep in the
  window reproduces; found only in another mode, or found as periodic Pn, is partly.
- **Sequences** (L5) and **Lyapunov sign patterns** (L6, H5): the sequence of classes (runs of ≥ 3
  xi values) or of exponent signs (runs of ≥ 2 xi values; "0" means |λ| ≤ max(0.002, 3 standard
  errors)) equal to the paper's is reproduced; same first and last element is partly.
- **H1**: chaos on ≥ 50 % of xi in [0.01, 0.015) reproduces; chaos only in other modes, phases or
  with short transients is partly. **H2**: ≥ 2 alternations P1 ↔ chaos below 0.028 reproduces, one
  (or ≥ 2 in another mode) partly. **H10**: no chaos at xi ≥ 0.04 in any mode, chaos below, P1 on
  ≥ 90 % above: reproduced; no chaos above only in the fixed-IC sweep: partly.
- **C1**: more class changes *and* a larger share outside the dominant class under light load:
  reproduced; one of the two: partly. **C2**: no chaos at xi ≥ 0.16 in every mode of both loads:
  reproduced; in the fixed-IC sweeps only: partly.
- Classification thresholds are those of `gearpair/classify.py` and are the same for every point.
"""


# ------------------------------------------------------------------------------------------
def transient_section(data: Data):
    lines = []
    for load in ("light", "heavy"):
        recs = data.sweep[load]
        st = [r["settle_periods"] for r in recs if r.get("settle_periods") is not None]
        if not st:
            continue
        worst = max(recs, key=lambda r: r.get("settle_periods") or -1)
        lines.append(f"- {load}: periodic points settle (all later n-returns within the return "
                     f"tolerance) after a median of {int(np.median(st))} periods, 90 % within "
                     f"{int(np.percentile(st, 90))}, the slowest {worst['settle_periods']} at "
                     f"xi = {worst['value']:.4f} ({worst['class']}); transient used "
                     f"{recs[0]['transient']} ("
                     + (f"{recs[0]['transient'] / max(1, worst['settle_periods']):.1f}× the "
                        "slowest)." if worst['settle_periods'] else "none needed)."))
        un = [r["value"] for r in recs if r["class"] == "unresolved"]
        if un:
            lines.append(f"  {len(un)} point(s) unresolved (no period ≤ 64 closes, λ < 0): "
                         + ", ".join(f"{u:.4f}" for u in un[:12]))
        sp = data.spots[load]
        for xi, ev in sp.items():
            by = {}
            for r in ev["runs"]:
                by.setdefault(r["tag"], []).append(r)
            line = [f"{r['transient']} → {r['class']}" for r in by.get("short", [])]
            line += [f"{r['transient']} → {r['class']}" for r in by.get("default", [])]
            line += [f"{r['transient']} → {r['class']}" for r in by.get("long", [])]
            lines.append(f"  - xi = {xi}: transient periods → class: " + ", ".join(line))
    return "\n".join(lines)


def coexistence_section(data: Data):
    lines = []
    for load in ("light", "heavy"):
        recs = data.ics[load]
        if not recs:
            continue
        by = {}
        for r in recs:
            by.setdefault(round(r["value"], 10), []).append(r["class"])
        multi = {k: v for k, v in by.items() if len(set(v)) > 1}
        lines.append(f"- {load}: at {len(multi)} of {len(by)} xi values the "
                     f"{len(next(iter(by.values())))} initial conditions end on different "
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


def observations_section(data: Data):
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


def write_report(out):
    data = Data(out)
    info = data.info
    rows = []
    counts = Counter()
    for cid, load, text, check in CLAIMS:
        try:
            model, verdict, ev = check(data)
        except Exception as e:  # a missing file must show, not hide a row
            model, verdict, ev = "n/a", NOT, f"check failed: {e!r}"
        counts[verdict] += 1
        rows.append((cid, text, model, verdict, ev))
    esc = lambda s: str(s).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    md = ["# Reproduction of Wang, Shan & Chen (2022), results section, with the GearPair FMU",
          "",
          "Generated by `python -m gearpair reproduce` (`./scripts/reproduce`) from the measured "
          "data in this directory; every number and verdict below is computed from the JSON files "
          "by `scripts/gearpair/report.py`.",
          "",
          "## Setup", ""]
    t = info.get("timing_seconds", {})
    md += [f"- Model: eq. 17 of the paper, integrated by the FMU with RK4, h = T/200, contact "
           f"crossings x = ±b located (default) — the solver the paper calls Runge–Kutta.",
           f"- Light load Fh = 0.3, heavy load Fh = 0.1; Fm = 0.1, eps = 0.1, b = 0.5, omega = 1, "
           f"phi = 0 unless stated.",
           f"- Sweeps: {info.get('n_xi', '?')} values of xi in [0.01, 0.2], initial condition "
           f"(0, 0), {info.get('transient', '?')} transient + {info.get('keep', '?')} kept mesh "
           f"periods per value; continuation up and down ({info.get('transient_cont', '?')} "
           f"periods after each step, state carried); {len(info.get('sweep_ics', []))} initial "
           f"conditions and phases phi = π/2, π, 3π/2 on {info.get('n_xi_extra', '?')} values.",
           f"- Spot points: 25 initial conditions in [−2, 2]², phi = k·π/4, transients "
           f"{info.get('short_transients', '?')}, {info.get('transient', '?')} and "
           f"{info.get('long_transient', '?')}, h = T/{info.get('fine_steps', '?')}, and the "
           f"paper's plain RK4 (no contact location).",
           f"- Classification (`gearpair/classify.py`): period-n if all n-returns of the kept "
           f"Poincaré points close within 1e-3 of the attractor size (n ≤ 64); otherwise chaos if "
           f"λ > max(0.002, 3 s.e.), quasi-periodic if |λ| is below that, unresolved if λ is "
           f"clearly negative.",
           f"- Machine: {info.get('machine', '?')}, {info.get('workers', '?')} worker processes; "
           f"total run time {t.get('total', '?')} s "
           f"({', '.join(f'{k} {v} s' for k, v in t.items() if k != 'total')}).",
           "",
           f"Verdicts: {counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, "
           f"{counts[NOT]} not reproduced (of {len(rows)} claims).",
           "",
           "## Claims", "",
           "| # | claim of the paper | what the model does | verdict | evidence |",
           "|---|---|---|---|---|"]
    for cid, text, model, verdict, ev in rows:
        md.append(f"| {cid} | {esc(text)} | {esc(model)} | **{verdict}** | {esc(ev)} |")
    md += ["", RULES, "## Regimes measured", ""]
    for load in ("light", "heavy"):
        for k, v in data.all_modes(load).items():
            if v:
                md.append(f"- {load}, {k}: " + fmt_runs(runs(v), 60))
    md += ["", "## Observations", "", observations_section(data), "",
           "## Transients", "", transient_section(data), "",
           "## Coexisting attractors, phase and continuation", "", coexistence_section(data), "",
           "## Figures", ""]
    for load in ("light", "heavy"):
        for suffix, what in (("", "fixed IC (0, 0)"), ("-continuation", "continuation"),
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
    md.append("")
    with open(os.path.join(out, "REPRODUCTION.md"), "w") as f:
        f.write("\n".join(md))
    return rows

"""The report's verdict rules on synthetic records (no FMU): every claim gets each of its possible
verdicts from data built to have exactly that answer, and missing data gives "no data"."""
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair import report as R  # noqa: E402

LAM = {"chaos": 0.05, "quasi-periodic": 0.0, "unresolved": -0.05}


def rec(value, cls, lam=None, curves=None, mode="fixed", ic=(0.0, 0.0), early=(), phi=0.0,
        transient=2000, tag=None):
    """A record in the package's format with the fields the rules read."""
    period = int(cls[1:]) if cls.startswith("P") and cls[1:].isdigit() else None
    if cls.startswith("QP"):
        curves, cls = int(cls[2:]), "quasi-periodic"
    r = {"value": float(value), "xi": float(value), "param": "xi", "class": cls,
         "period": period, "curves": curves,
         "lyapunov": LAM.get(cls, -0.01) if lam is None else lam, "lyapunov_stderr": 0.0,
         "mode": mode, "initial_condition": list(ic), "early_lyapunov": list(early),
         "transient": transient, "keep": 256, "clusters": curves or period or 1,
         "settle_periods": None, "params": {"omega": 1.0, "phi": phi, "xi": float(value)}}
    if tag:
        r["tag"] = tag
    return r


def line(lo, hi, n, cls_of, **kw):
    """n records evenly over [lo, hi] with class cls_of(value) (a str or a function)."""
    vals = [lo + (hi - lo) * i / (n - 1) for i in range(n)] if n > 1 else [lo]
    f = cls_of if callable(cls_of) else (lambda v: cls_of)
    return [rec(v, f(v), **kw) for v in vals]


def verdict(data, cid):
    check = next(c for i, _, _, c in R.CLAIMS if i == cid)
    return check(data)[1]


def data(light=None, heavy=None, **modes):
    d = R.Data()
    d.sweep["light"] = light or []
    d.sweep["heavy"] = heavy or []
    for key, recs in modes.items():          # e.g. cont_light_up=[...], ics_heavy=[...]
        kind, load, *rest = key.split("_")
        if kind == "cont":
            d.cont[load][rest[0]] = recs
        else:
            getattr(d, kind)[load] = recs
    return d


# ------------------------------------------------------------------------------------------
def test_every_claim_says_no_data_on_an_empty_directory(tmp_path):
    rows = R.write_report(str(tmp_path))
    assert len(rows) == len(R.CLAIMS) == 22
    assert {R.base(v) for _, _, _, v, _ in rows} == {R.NODATA}
    md = (tmp_path / "REPRODUCTION.md").read_text()
    table = [ln for ln in md.splitlines() if ln.startswith("| L") or ln.startswith("| H")
             or ln.startswith("| C")]
    assert table and all("**no data**" in ln for ln in table)
    assert "0 reproduced" in md and "22 no data" in md


def test_partly_qualifiers_are_distinct_and_parse():
    assert R.partly(R.TRANSIENT, R.OTHER_IC, R.TRANSIENT) == \
        "partly: only as a transient, with another initial condition"
    assert R.base(R.partly(R.TRANSIENT)) == R.PARTLY
    assert R.TRANSIENT != R.OTHER_IC


def test_labels_carry_the_curve_count():
    recs = line(0.01, 0.05, 5, "chaos") + line(0.06, 0.08, 3, "QP2") + \
        line(0.09, 0.11, 3, "QP4") + line(0.12, 0.2, 5, "P2")
    assert R.regime_sequence(recs) == ["chaos", "QP2", "QP4", "P2"]
    # without a curve count (old records) the two windows merge: no paper sequence possible
    for r in recs:
        r.pop("curves")
    assert R.regime_sequence(recs) == ["chaos", "quasi-periodic", "P2"]


# ------------------------------------------------------------------------------------------
# regime fractions: L1 (chaos in [0.01, 0.11)), L4 (P2 in [0.12, 0.2]), H4 (P1 in [0.04, 0.2])
@pytest.mark.parametrize("cid,load,lo,hi,cls", [("L1", "light", 0.01, 0.109, "chaos"),
                                                 ("L4", "light", 0.12, 0.2, "P2"),
                                                 ("H4", "heavy", 0.04, 0.2, "P1")])
def test_fraction_rules(cid, load, lo, hi, cls):
    other = "P1" if cls != "P1" else "P3"
    mix = lambda share: (lambda v: cls if (v - lo) / (hi - lo) < share else other)  # noqa: E731
    full = line(lo, hi, 20, cls)
    assert verdict(data(**{load: full}), cid) == R.REPRODUCED
    assert verdict(data(**{load: line(lo, hi, 20, mix(0.6))}), cid) == R.partly(R.PART_RANGE)
    d = data(**{load: line(lo, hi, 20, other), f"cont_{load}_up": line(lo, hi, 20, cls)})
    assert verdict(d, cid) == R.partly(R.CONTINUATION)
    d = data(**{load: line(lo, hi, 20, other), f"short_{load}": line(lo, hi, 20, cls)})
    assert verdict(d, cid) == R.partly(R.TRANSIENT)
    assert verdict(data(**{load: line(lo, hi, 20, other)}), cid) == R.NOT
    assert verdict(data(), cid) == R.NODATA
    # values outside the claim's range are no data for it
    assert verdict(data(**{load: line(0.3, 0.4, 3, cls)}), cid) == R.NODATA


# L2: an (n-fold) quasi-periodic regime just after the end of the chaos
def test_after_chaos_rule():
    chaos = line(0.01, 0.10, 10, "chaos")
    after = lambda cls: chaos + line(0.102, 0.108, 3, cls) + line(0.12, 0.2, 5, "P2")  # noqa
    assert verdict(data(light=after("QP2")), "L2") == R.REPRODUCED
    assert verdict(data(light=after("P2")), "L2") == R.partly(R.OTHER_KIND)
    d = data(light=after("P1"), ics_light=after("QP2"))
    assert verdict(d, "L2") == R.partly(R.OTHER_IC)
    assert verdict(data(light=after("P1")), "L2") == R.NOT
    assert verdict(data(light=line(0.01, 0.2, 10, "P2")), "L2") == R.NOT   # no chaos at all
    assert verdict(data(), "L2") == R.NODATA


# L3, H3: a short n-fold quasi-periodic window
@pytest.mark.parametrize("cid,load,lo,hi,n", [("L3", "light", 0.10, 0.12, 4),
                                               ("H3", "heavy", 0.025, 0.04, 3)])
def test_window_rules(cid, load, lo, hi, n):
    base = line(lo, hi - 1e-4, 8, "P1")
    win = lambda cls: base[:3] + [rec(b["value"], cls) for b in base[3:5]] + base[5:]  # noqa
    assert verdict(data(**{load: win(f"QP{n}")}), cid) == R.REPRODUCED
    assert verdict(data(**{load: win(f"QP{n + 1}")}), cid) == R.NOT   # wrong number of curves
    assert verdict(data(**{load: win(f"P{n}")}), cid) == R.partly(R.OTHER_KIND)
    d = data(**{load: base, f"cont_{load}_down": win(f"QP{n}")})
    assert verdict(d, cid) == R.partly(R.CONTINUATION)
    d = data(**{load: base, f"short_{load}": win(f"QP{n}")})
    assert verdict(d, cid) == R.partly(R.TRANSIENT)
    assert verdict(data(**{load: base}), cid) == R.NOT
    assert verdict(data(), cid) == R.NODATA


# L5: the regime sequence
def test_sequence_rule_can_be_reproduced():
    paper = line(0.01, 0.05, 5, "chaos") + line(0.06, 0.08, 3, "QP2") + \
        line(0.09, 0.11, 3, "QP4") + line(0.12, 0.2, 5, "P2")
    assert verdict(data(light=paper), "L5") == R.REPRODUCED
    ends = line(0.01, 0.05, 5, "chaos") + line(0.06, 0.1, 4, "P4") + line(0.12, 0.2, 5, "P2")
    assert verdict(data(light=ends), "L5") == R.partly(R.ENDS_ONLY)
    assert verdict(data(light=ends, cont_light_up=paper), "L5") == R.partly(R.CONTINUATION)
    assert verdict(data(light=line(0.01, 0.2, 10, "P1")), "L5") == R.NOT
    assert verdict(data(), "L5") == R.NODATA


# L6, H5: signs of the exponent
def test_lyapunov_pattern_rules():
    plus, zero, minus = (lambda v: "chaos"), (lambda v: "QP1"), (lambda v: "P2")
    light = line(0.01, 0.05, 5, plus) + line(0.06, 0.08, 3, zero) + line(0.1, 0.2, 5, minus)
    assert verdict(data(light=light), "L6") == R.REPRODUCED
    ends = line(0.01, 0.05, 5, plus) + line(0.1, 0.2, 5, minus)
    assert verdict(data(light=ends), "L6") == R.partly(R.ENDS_ONLY)
    assert verdict(data(light=line(0.01, 0.2, 8, minus)), "L6") == R.NOT
    assert verdict(data(), "L6") == R.NODATA
    seq = ["chaos", "QP1", "P1", "QP1", "chaos", "QP1", "P1"]
    heavy = [r for k, c in enumerate(seq) for r in line(0.01 + 0.02 * k, 0.015 + 0.02 * k, 2, c)]
    assert verdict(data(heavy=heavy), "H5") == R.REPRODUCED
    assert verdict(data(heavy=line(0.01, 0.2, 8, "P1")), "H5") == R.NOT
    assert verdict(data(), "H5") == R.NODATA


# ------------------------------------------------------------------------------------------
# spot points
def spot(load, xi, default, long_=None, fine=None, ics=(), phases=(), short=(), plain=None,
         early=()):
    runs = [rec(xi, default, tag="default", early=early),
            rec(xi, long_ or default, tag="long", transient=10000),
            rec(xi, fine or default, tag="fine")]
    runs[2]["params"]["stepsPerPeriod"] = 800
    runs += [rec(xi, c, tag="ic", ic=(1.0, 1.0)) for c in ics]
    runs += [rec(xi, c, tag="phase", phi=0.5 * k) for k, c in enumerate(phases)]
    runs += [rec(xi, c, tag="short", transient=100) for c in short]
    if plain:
        runs.append(rec(xi, plain, tag="plain_rk4"))
        runs[-1]["params"]["stepsPerPeriod"] = 200
    d = R.Data()
    d.spots[load][f"{xi:g}"] = {"point": {"class": runs[0]["class"], "spectral_peaks": [1.0]},
                                "runs": runs}
    return d


SPOTS = [("L7", "light", 0.05, "chaos", "P1"), ("L8", "light", 0.11, "QP2", "P2"),
         ("L9", "light", 0.113, "QP4", "P4"), ("L10", "light", 0.16, "P2", "QP2"),
         ("H6", "heavy", 0.01, "chaos", "P1"), ("H7", "heavy", 0.021, "P1", "QP1"),
         ("H8", "heavy", 0.032, "QP3", "P3"), ("H9", "heavy", 0.16, "P1", "QP1")]


@pytest.mark.parametrize("cid,load,xi,claimed,near", SPOTS)
def test_spot_rules(cid, load, xi, claimed, near):
    other = "P7"                                   # neither the claim nor its near miss
    v = lambda d: verdict(d, cid)  # noqa: E731
    assert v(spot(load, xi, claimed)) == R.REPRODUCED
    assert v(spot(load, xi, claimed, long_=other)) == R.partly(R.NOT_ROBUST)
    assert v(spot(load, xi, claimed, fine=other)) == R.partly(R.NOT_ROBUST)
    # seen only in a short-transient run vs only from another initial condition
    assert v(spot(load, xi, other, short=[claimed])) == R.partly(R.TRANSIENT)
    assert v(spot(load, xi, other, ics=[other, claimed])) == R.partly(R.OTHER_IC)
    assert v(spot(load, xi, other, phases=[claimed])) == R.partly(R.OTHER_PHASE)
    assert v(spot(load, xi, other, plain=claimed)) == R.partly(R.PLAIN_RK4)
    assert v(spot(load, xi, other, ics=[claimed], short=[claimed])) == \
        R.partly(R.OTHER_IC, R.TRANSIENT)
    if claimed != "chaos":
        assert v(spot(load, xi, near)) == R.partly(R.OTHER_KIND)
    assert v(spot(load, xi, other)) == R.NOT
    assert v(R.Data()) == R.NODATA


@pytest.mark.parametrize("cid,load,xi", [("L7", "light", 0.05), ("H6", "heavy", 0.01)])
def test_chaos_seen_only_as_a_chaotic_transient(cid, load, xi):
    early = [0.06, 0.03, 0.02, -0.01, -0.01]       # 300 chaotic periods, then the attractor
    assert verdict(spot(load, xi, "P1", early=early), cid) == R.partly(R.TRANSIENT)
    assert verdict(spot(load, xi, "P1", early=[0.06, -0.01]), cid) == R.partly(R.TRANSIENT)
    assert verdict(spot(load, xi, "P1", early=[-0.01, 0.06]), cid) == R.NOT


# ------------------------------------------------------------------------------------------
def test_h1_brief_chaos_at_the_start():
    lo, hi = 0.01, 0.0149
    assert verdict(data(heavy=line(lo, hi, 6, "chaos")), "H1") == R.REPRODUCED
    d = data(heavy=line(lo, hi, 6, "P1", early=[0.05, 0.04, -0.01]))
    assert verdict(d, "H1") == R.partly(R.TRANSIENT)
    d = data(heavy=line(lo, hi, 6, "P1"), ics_heavy=line(lo, hi, 6, "chaos"))
    assert verdict(d, "H1") == R.partly(R.OTHER_IC)
    d = data(heavy=line(lo, hi, 6, "P1"), phases_heavy=line(lo, hi, 6, "chaos"))
    assert verdict(d, "H1") == R.partly(R.OTHER_PHASE)
    assert verdict(data(heavy=line(lo, hi, 6, "P1")), "H1") == R.NOT
    assert verdict(data(), "H1") == R.NODATA


def test_h2_alternation():
    alt = line(0.01, 0.0275, 8, lambda v: "P1" if int((v - 0.01) / 0.0045) % 2 == 0 else "chaos")
    assert verdict(data(heavy=alt), "H2") == R.REPRODUCED
    once = line(0.01, 0.0275, 8, lambda v: "P1" if v < 0.02 else "chaos")
    assert verdict(data(heavy=once), "H2") == R.partly(R.PART_RANGE)
    p1 = line(0.01, 0.0275, 8, "P1")
    assert verdict(data(heavy=p1, cont_heavy_up=alt), "H2") == R.partly(R.CONTINUATION)
    assert verdict(data(heavy=p1), "H2") == R.NOT
    assert verdict(data(), "H2") == R.NODATA


def test_h10_no_chaos_above():
    ok = line(0.01, 0.035, 5, "chaos") + line(0.04, 0.2, 8, "P1")
    assert verdict(data(heavy=ok), "H10") == R.REPRODUCED
    up = line(0.01, 0.035, 5, "P1") + line(0.04, 0.2, 8, lambda v: "chaos" if v > 0.15 else "P1")
    assert verdict(data(heavy=ok, cont_heavy_up=up), "H10") == R.partly(R.FIXED_ONLY)
    assert verdict(data(heavy=line(0.01, 0.2, 10, "P1")), "H10") == R.partly(R.PART_RANGE)
    assert verdict(data(heavy=up), "H10") == R.NOT
    assert verdict(data(), "H10") == R.NODATA


def test_c1_influence():
    busy = line(0.01, 0.2, 12, lambda v: ["chaos", "P2", "P4"][int(v * 60) % 3])
    calm = line(0.01, 0.2, 12, lambda v: "P3" if v < 0.03 else "P1")
    assert verdict(data(light=busy, heavy=calm), "C1") == R.REPRODUCED
    # more changes under light load but a smaller share outside the dominant class
    light = line(0.01, 0.2, 12, lambda v: "P1" if round((v - 0.01) / 0.19 * 11) % 4 == 0
                 else "P2")
    heavy = line(0.01, 0.2, 12, lambda v: "P1" if v < 0.1 else "P3")
    assert verdict(data(light=light, heavy=heavy), "C1") == R.partly(R.ONE_MEASURE)
    assert verdict(data(light=calm, heavy=busy), "C1") == R.NOT
    assert verdict(data(light=busy), "C1") == R.NODATA


def test_c2_damping_avoids_chaos():
    light = line(0.01, 0.2, 10, lambda v: "chaos" if v < 0.1 else "P2")
    heavy = line(0.01, 0.2, 10, lambda v: "chaos" if v < 0.02 else "P1")
    assert verdict(data(light=light, heavy=heavy), "C2") == R.REPRODUCED
    bad = line(0.01, 0.2, 10, "chaos")
    assert verdict(data(light=light, heavy=heavy, ics_light=bad), "C2") == \
        R.partly(R.FIXED_ONLY)
    assert verdict(data(light=bad, heavy=heavy), "C2") == R.NOT
    assert verdict(data(heavy=heavy), "C2") == R.NODATA


def test_every_claim_is_covered_here():
    """Each claim id of the report appears in a test above (this file is the rules' spec)."""
    text = open(__file__).read()
    for cid, _, _, _ in R.CLAIMS:
        assert f'"{cid}"' in text, cid

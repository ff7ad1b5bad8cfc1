"""The read-outs over many pieces skip the pieces that cannot matter, and that changes nothing.

``SimResult.extremum`` solves the pieces best bound first and stops when no bound can beat the
best exact value; ``SimResult.crossings`` skips a piece that stays on one side of the level.
Here both are set against the plain route, every piece solved by ``piecewise.extrema`` and
``piecewise.crossings``, on runs of many pieces (a sampled drive's 420 periods, a shut-off, a
whole tightening): the same instants and values, bit for bit.
"""
import numpy as np
import pytest

from nutrunner_helpers.models import digital as D
from nutrunner_helpers.models.tightening import tighten
from nutrunner_helpers.solver import piecewise as pw
from nutrunner_helpers.studies import digital as SD


def _every_piece_extremum(res, name, kind, t_from=-np.inf):
    best = None
    for p in res.pieces:
        if p.t[-1] < t_from:
            continue
        row = res._row(name, p)
        tx, yx, tn, yn = pw.extrema(p.M, p.t, p.Z, row, refined=res._refined(p))
        t_c, y_c = (tx, yx) if kind == "max" else (tn, yn)
        if best is None or (y_c > best[1] if kind == "max" else y_c < best[1]):
            best = (t_c, y_c)
    return best


def _every_piece_crossings(res, name, level):
    out = []
    for p in res.pieces:
        for tc, d in pw.crossings(p.M, p.t, p.Z, res._row(name, p), level, refined=res._refined(p)):
            if not out or tc > out[-1][0] + 1e-15 * max(1.0, abs(tc)):
                out.append((tc, d))
    return out


@pytest.fixture(scope="module")
def runs(params):
    s = D.settings(params)
    tun = D.speed_tuning(params, s)
    cycle = SD.limit_cycle(params, s, tun)["result"]
    shut = SD.shutoff(params, s, tun)
    tight = tighten(params, joint="hard").sim
    return {"cycle": (cycle, ["angle_error", "current", "speed_motor"], 0.01),
            "shutoff": (shut["result"], ["torque_joint", "speed_out", "current"], -np.inf),
            "tightening": (tight, ["current", "speed_motor"], -np.inf)}


@pytest.mark.parametrize("case", ["cycle", "shutoff", "tightening"])
def test_pruned_extrema_are_those_of_every_piece(runs, case):
    res, names, t_from = runs[case]
    assert len(res.pieces) >= 10, f"{case}: only {len(res.pieces)} pieces, nothing to prune"
    for name in names:
        for kind in ("max", "min"):
            fresh = type(res)(**{k: getattr(res, k) for k in res.__dataclass_fields__})   # no caches
            got = fresh.extremum(name, kind, t_from=t_from)
            want = _every_piece_extremum(res, name, kind, t_from)
            assert got == want, f"{case} {name} {kind}: pruned {got}, every piece {want}"


@pytest.mark.parametrize("case", ["cycle", "shutoff", "tightening"])
def test_pruned_crossings_are_those_of_every_piece(runs, case):
    res, names, _ = runs[case]
    for name in names:
        y = res[name]
        for level in np.quantile(y, [0.1, 0.5, 0.9]):
            got = res.crossings(name, float(level))
            want = _every_piece_crossings(res, name, float(level))
            assert got and got == want, f"{case} {name} at {level:.6g}: pruned {got[:3]}, every piece {want[:3]}"


@pytest.mark.parametrize("case", ["cycle", "shutoff", "tightening"])
def test_crossings_in_a_span_are_those_of_every_piece_in_it(runs, case):
    """``crossings(..., t_from, t_to)`` looks into the pieces that overlap the span only: the
    instants are those of every piece that lie in it (notebook 19's shut-off reads its crossing up
    to the sample that detected it)."""
    res, names, _ = runs[case]
    t0, t1 = float(res.t[0]), float(res.t[-1])
    for name in names:
        level = float(np.quantile(res[name], 0.5))
        every = _every_piece_crossings(res, name, level)
        assert len(every) >= 1, f"{case} {name}: no crossing to look for"
        for a, b in ((t0 + 0.25 * (t1 - t0), t0 + 0.6 * (t1 - t0)), (every[0][0], every[0][0]), (-np.inf, every[0][0])):
            got = res.crossings(name, level, t_from=a, t_to=b)
            assert got == [c for c in every if a <= c[0] <= b], f"{case} {name} in [{a:.6g}, {b:.6g}] s: {got[:3]}"


def test_an_extremum_in_a_span_reads_only_the_steps_of_the_long_piece_in_it(params):
    """A read-out over the last moments of a long piece cuts the piece to its steps in the span
    (a tightening's reported torque, from a sample before the shut-off, lies in a piece of
    thousands of steps): the same value as the whole piece solved by ``piecewise.extrema``, and
    no lower than the signal at 4000 instants of the span from ``SimResult.at``."""
    res = tighten(params, joint="soft").sim
    long = max(res.pieces, key=lambda p: p.t.size)
    assert long.t.size > 1000, f"the longest piece has {long.t.size} samples"
    t_from = float(long.t[-1] - 40 * (long.t[1] - long.t[0]) - 1e-7)      # inside, 40 steps from its end
    for name, kind in (("torque_measured", "max"), ("current", "max"), ("current", "min")):
        fresh = type(res)(**{k: getattr(res, k) for k in res.__dataclass_fields__})    # no caches
        t_c, y_c = fresh.extremum(name, kind, t_from=t_from)
        cut = [c for _, c in fresh._cuts.values() if c.t.size < long.t.size and c.M is long.M]
        assert cut and cut[0].t.size <= 43, f"{name}: the long piece was not cut ({[c.t.size for c in cut]})"
        assert t_c >= t_from, f"{name} {kind}: at {t_c} s, before the span"
        ts = np.linspace(t_from, float(res.t[-1]), 4000)
        dense = np.array([res.at(name, float(t)) for t in ts])
        sampled = dense.max() if kind == "max" else dense.min()
        scale = float(np.max(np.abs(dense)))
        assert (y_c - sampled) * (1 if kind == "max" else -1) >= -1e-12 * scale, \
            f"{name} {kind}: exact {y_c!r} short of the sampled {sampled!r}"
        assert abs(y_c - sampled) <= 1e-3 * scale, f"{name} {kind}: exact {y_c!r}, sampled {sampled!r}"
        whole = _every_piece_extremum(res, name, kind, t_from)
        if whole[0] >= t_from:              # the whole pieces' extremum lies in the span: the same
            assert abs(whole[1] - y_c) <= 1e-12 * scale and abs(whole[0] - t_c) <= 1e-9, \
                f"{name} {kind}: cut {(t_c, y_c)}, whole pieces {whole}"


def test_an_extremum_over_a_span_inside_a_piece_is_the_closed_form_at_its_ends_on_any_grid(params):
    """Over a span inside one piece where the measured torque rises (the last steps before the
    shut-off), its minimum is the torque at the span's start and its maximum the torque at its
    end, from the closed form, and both are the same on a 1 ms output grid as on the default
    0.2 ms: the span is cut where it starts and ends, not at the grid steps around it."""
    got = {}
    for dt in (None, 1e-3):
        r = tighten(params, joint="soft") if dt is None else tighten(params, joint="soft", dt=dt)
        sim = r.sim
        t_off = r.shutoff_time
        a, b = t_off - 7.3e-3, t_off - 1.9e-3                 # inside the final step's long piece
        assert any(p.t[0] < a and b < p.t[-1] for p in sim.pieces), "the span is not inside one piece"
        lo, hi = sim.extremum("torque_measured", "min", a, b), sim.extremum("torque_measured", "max", a, b)
        ya, yb = sim.at("torque_measured", a), sim.at("torque_measured", b)
        assert ya < yb, "the measured torque does not rise over the span"
        assert lo == (pytest.approx(a, abs=1e-15), pytest.approx(ya, rel=1e-12)), (dt, lo, (a, ya))
        assert hi == (pytest.approx(b, abs=1e-15), pytest.approx(yb, rel=1e-12)), (dt, hi, (b, yb))
        got[dt] = (lo[1], hi[1])
    assert got[1e-3] == pytest.approx(got[None], rel=1e-7), got


def test_an_extremum_over_an_empty_span_is_an_error_and_over_an_instant_the_value_there(runs):
    """A span whose start is after its end (or NaN) is refused in one line; a span of one
    instant inside a piece gives the signal's value there (``SimResult.at``)."""
    res, names, _ = runs["tightening"]
    t_mid = float(res.t[len(res.t) // 3])
    for a, b in ((t_mid, t_mid / 2), (float("nan"), t_mid)):
        with pytest.raises(ValueError, match="span .* is empty"):
            res.extremum("current", "max", t_from=a, t_to=b)
    t_in = t_mid + 0.37 * float(res.t[1] - res.t[0])
    for kind in ("max", "min"):
        t_c, y_c = res.extremum("current", kind, t_from=t_in, t_to=t_in)
        assert t_c == t_in and y_c == pytest.approx(res.at("current", t_in), rel=1e-12, abs=1e-12)

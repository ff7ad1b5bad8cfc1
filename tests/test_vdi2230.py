"""VDI 2230 bolt model (notebook 15): formulas against published values and other routes.

Every comparison is between two different routes: the basic thread profile
against the tabulated geometry, the elastic rule against the published 1986
tables and Strobl's table, VDI's torque formula against the lead-angle route,
the closed forms against numeric roots and derivatives, and the quasi-static
stress against a simulated tightening.
"""
import math

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from nutrunner_helpers import checks, screw, tasks, vdi2230 as V
from nutrunner_helpers.loading.parameters import DATA_DIR, ParameterError, load_bolt, printed_half_unit

RAW = yaml.safe_load((DATA_DIR / "thread_M8.yaml").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def bolt():
    return load_bolt()


def _printed_tol_mm(key):
    return printed_half_unit(RAW["thread"][key]["value"]) * 1e-3


# -- geometry: basic profile against the tables ----------------------------------
def test_basic_profile_gives_the_tabulated_diameters(bolt):
    t = bolt.thread
    assert abs(V.basic_pitch_diameter(t.d, t.P) - t.d2) <= _printed_tol_mm("pitch_diameter")
    assert abs(V.basic_minor_diameter(t.d, t.P) - t.d3) <= _printed_tol_mm("minor_diameter")


def test_area_formulas_give_the_tabulated_areas(bolt):
    t = bolt.thread
    for key, formula, table in (("stress_area", V.stress_area_formula(t.d2, t.d3), t.A_s),
                                ("minor_area", V.minor_area_formula(t.d3), t.A_d3)):
        tol = printed_half_unit(RAW["thread"][key]["value"]) * 1e-6
        assert abs(formula - table) <= tol, key


# -- the elastic rule against the 1986 tables and Strobl --------------------------
def test_elastic_rule_gives_the_1986_table_preloads(bolt):
    t, g, p = bolt.thread, bolt.grade, bolt.published
    for side in ("low", "high"):
        F = V.preload_elastic_limit(t, g, p[f"t1986_mu_{side}"], bolt.nu)
        assert abs(F - p[f"t1986_preload_{side}"]) <= 0.5 * p["t1986_preload_step"], side


def test_torque_factor_within_the_1986_tables_torque_over_preload(bolt):
    """M_A/F_V of the table, each printed to its step, brackets VDI's torque factor."""
    t, p = bolt.thread, bolt.published
    for side in ("low", "high"):
        mu = p[f"t1986_mu_{side}"]
        M, F = p[f"t1986_torque_{side}"], p[f"t1986_preload_{side}"]
        dM, dF = 0.5 * p["t1986_torque_step"], 0.5 * p["t1986_preload_step"]
        assert (M - dM) / (F + dF) <= V.torque_factor(t, mu, mu) <= (M + dM) / (F - dF), side


def test_elastic_rule_gives_strobls_torque(bolt):
    t, g, p = bolt.thread, bolt.grade, bolt.published
    mu = p["strobl_mu"]
    M = V.preload_elastic_limit(t, g, mu, bolt.nu) * V.torque_factor(t, mu, mu)
    assert abs(M - p["strobl_torque"]) <= 0.5 * p["strobl_torque_step"]


def test_the_2003_rule_does_not_reproduce_the_1986_table(bolt):
    """The check above can fail: VDI's 3/4 torsion gives preloads far outside the 1986 precision."""
    t, g, p = bolt.thread, bolt.grade, bolt.published
    F = V.preload_at_yield(t, g, p["t1986_mu_high"], bolt.nu)
    assert F - p["t1986_preload_high"] > 10 * p["t1986_preload_step"]


# -- closed forms against numeric roots -----------------------------------------
@pytest.mark.parametrize("mu", [0.0, 0.08, 0.12, 0.2])
def test_elastic_limit_closed_form_is_the_root_of_the_stress(bolt, mu):
    t, g = bolt.thread, bolt.grade
    root = brentq(lambda F: V.assembly_stress(t, F, mu) - 0.9 * g.R_p02, 1.0, 1e6, xtol=1e-9)
    assert V.preload_elastic_limit(t, g, mu, 0.9) == pytest.approx(root, rel=1e-10)


@pytest.mark.parametrize("mu", [0.08, 0.12, 0.16])
def test_F_Mzul_is_the_root_with_three_quarters_torsion(bolt, mu):
    """F_Mzul's linearised tan(phi + rho') ~ tan phi + tan rho' drops tan phi tan rho': that is the tolerance."""
    t, g = bolt.thread, bolt.grade
    root = brentq(lambda F: V.assembly_stress(t, F, mu, V.VDI_TORSION) - 0.9 * g.R_p02, 1.0, 1e6, xtol=1e-9)
    dropped = math.tan(V.lead_angle(t)) * math.tan(V.friction_angle(t, mu))
    assert abs(V.preload_at_yield(t, g, mu, 0.9) / root - 1) <= dropped


def test_torque_split_sums_to_the_lead_angle_route(bolt):
    t = bolt.thread
    for mu_G, mu_K in [(0.08, 0.08), (0.10, 0.14), (0.16, 0.10), (0.0, 0.0)]:
        split = V.torque_split(t, 20e3, mu_G, mu_K)
        direct = V.torque_lead_angle(t, 20e3, mu_G, mu_K)
        total = split["pitch"] + split["thread"] + split["head"]
        assert abs(total - direct) <= 20e3 * V.coefficient_bound(t, mu_G), (mu_G, mu_K)


def test_torque_rate_is_the_slope_of_the_torque_angle_curve(bolt, params):
    t, g, r = bolt.thread, bolt.grade, bolt.resilience
    k = V.bolt_stiffness(t, r, params.screw.E, params.screw.L0)
    phi = np.array([0.5, 0.5 + 1e-6])
    M = V.torque_angle(t, g, phi, 0.1, 0.12, k, V.hardening_ratio(t, r, params.screw.E, g.E_t, params.screw.L0))
    assert (M[1] - M[0]) / 1e-6 == pytest.approx(V.torque_rate(t, 0.1, 0.12, k), rel=1e-8)


def test_bolt_stiffness_of_a_plain_rod(bolt, params):
    """With no head, nut, engaged or free thread the bolt is a rod E A_N / l_K."""
    import dataclasses

    r0 = dataclasses.replace(bolt.resilience, head_ratio=0.0, engaged_ratio=0.0, nut_ratio=0.0,
                             free_thread_length=0.0)
    assert V.bolt_stiffness(bolt.thread, r0, params.screw.E, params.screw.L0) == pytest.approx(
        screw.axial_stiffness(params.screw), rel=1e-12)


def test_hardening_ratio_limits(bolt, params):
    """All of the bolt in the thread: the ratio is E_t/E; nothing in the thread: it stays elastic."""
    import dataclasses

    t, g, E = bolt.thread, bolt.grade, params.screw.E
    all_thread = dataclasses.replace(bolt.resilience, head_ratio=0.0, nut_ratio=0.0, engaged_ratio=0.0,
                                     free_thread_length=params.screw.L0)
    assert V.hardening_ratio(t, all_thread, E, g.E_t, params.screw.L0) == pytest.approx(g.E_t / E, rel=1e-12)
    no_thread = dataclasses.replace(all_thread, free_thread_length=0.0)
    assert V.hardening_ratio(t, no_thread, E, g.E_t, params.screw.L0) == pytest.approx(1.0, rel=1e-12)
    ratio = V.hardening_ratio(t, bolt.resilience, E, g.E_t, params.screw.L0)
    assert g.E_t / E < ratio < 1


def test_bilinear_law_is_continuous_and_hardens(bolt, params):
    t, g = bolt.thread, bolt.grade
    k, E = 8e7, params.screw.E
    Fy = float(V.preload_at_yield(t, g, 0.1, 1.0))
    xy = Fy / k
    F = V.bolt_force(np.array([xy * (1 - 1e-12), xy, xy * 2]), k, Fy, g.E_t / E)
    assert F[0] == pytest.approx(Fy, rel=1e-9) and F[1] == pytest.approx(Fy, rel=1e-12)
    assert (F[2] - F[1]) / xy == pytest.approx(k * g.E_t / E, rel=1e-9)


# -- a simulated tightening against the quasi-static stress ---------------------------
def test_simulated_tightening_gives_the_assembly_stress(bolt, params):
    """The notebook-10 drivetrain tightening a joint whose friction lever is VDI's; its stop
    split into preload (from the angle) and thread torque (screw torque less head friction)."""
    t, s, mu = bolt.thread, params.screw, 0.10
    lever = V.VDI_THREAD * t.d2 * mu + mu * V.head_friction_diameter(t) / 2
    res, met = tasks.clamping_run(params, tasks.clamping_controller(params, "PI"), 25.0,
                                  mu=lever / s.r_s, n_samples=300)
    assert res.status == "target reached"
    F = float(screw.axial_force(s, met["angle"]))
    M_G = met["torque_screw_end"] - F * mu * V.head_friction_diameter(t) / 2
    sim = math.sqrt((F / t.A_s) ** 2 + 3 * (M_G / V.polar_modulus(t)) ** 2)
    M_quasi = met["torque_end"] - params.drivetrain.d_j * met["speed_out_end"]
    vdi = V.assembly_stress(t, V.preload_at_torque(t, M_quasi, mu, mu), mu)
    K = V.torque_factor(t, mu, mu)
    rel = V.coefficient_bound(t, 0.0) / K + V.coefficient_bound(t, mu) / (V.thread_torque(t, 1.0, mu))
    assert abs(sim / vdi - 1) <= rel
    assert math.isfinite(sim) and sim > 0


# -- bad input -----------------------------------------------------------------------
@pytest.mark.parametrize("call", [
    lambda b: V.torque_factor(b.thread, -0.1, 0.1),
    lambda b: V.torque_factor(b.thread, 0.1, 1.2),
    lambda b: V.torque_factor(b.thread, float("nan"), 0.1),
    lambda b: V.assembly_stress(b.thread, -5.0, 0.1),
    lambda b: V.preload_at_yield(b.thread, b.grade, 0.1, 0.0),
    lambda b: V.preload_at_yield(b.thread, b.grade, 0.1, 1.5),
    lambda b: V.utilisation(b.thread, b.grade, 25.0, 0.1, 0.1, "plastic"),
    lambda b: V.preload_at_torque(b.thread, float("inf"), 0.1, 0.1),
    lambda b: V.bolt_force(1e-4, -1.0, 1e4, 0.01),
])
def test_bad_input_is_one_line(bolt, call):
    with pytest.raises(ValueError) as exc:
        call(bolt)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("old,new,where", [
    ("{value: 7.188,", "{value: 8.5,", "thread.pitch_diameter"),
    ('unit: "mm^2", symbol: A_s', 'unit: "mm", symbol: A_s', "thread.stress_area"),
    ("{value: 9,     unit", "{value: 12,     unit", "head.hole_diameter"),
    ("{value: 640,", "{value: 900,", "grade.yield_strength"),
    ("{value: 0.9,", "{value: 1.9,", "assembly.utilisation"),
    ("  nut_ratio:", "  nut_ratioo:", "resilience.nut_ratio"),
])
def test_bad_data_is_refused_naming_the_file_and_key(data_copy, old, new, where):
    path = data_copy / "thread_M8.yaml"
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(ParameterError) as exc:
        load_bolt(data_copy)
    msg = str(exc.value)
    assert "thread_M8.yaml" in msg and where in msg and "\n" not in msg


# -- the exercise ---------------------------------------------------------------------
MU_G, MU_K = 0.10, 0.16          # the notebook's exercise: oiled thread, dry nut face


def test_exercise_accepts_the_torque_at_nu(bolt):
    right = V.tightening_torque(bolt.thread, bolt.grade, MU_G, MU_K, bolt.nu)
    assert checks.exercise_15_torque(bolt, MU_G, MU_K, right)
    assert checks.exercise_15_torque(bolt, MU_G, MU_K, float(f"{right:.3g}"))
    same = V.tightening_torque(bolt.thread, bolt.grade, 0.10, 0.10, bolt.nu)
    assert checks.exercise_15_torque(bolt, 0.10, 0.10, same)


def test_exercise_rejects_the_common_mistakes(bolt):
    t, g, nu = bolt.thread, bolt.grade, bolt.nu
    K = V.torque_factor(t, MU_G, MU_K)
    F_zul = V.preload_at_yield(t, g, MU_G, nu)
    wrong = {
        "no head friction": F_zul * (V.VDI_PITCH * t.P + V.VDI_THREAD * t.d2 * MU_G),
        "F/A without torsion": nu * g.R_p02 * t.A_s * K,
        "nominal area": nu * g.R_p02 * math.pi * t.d ** 2 / 4 * K,
        "full elastic torsion": V.preload_elastic_limit(t, g, MU_G, nu) * K,
        "nu = 1": V.preload_at_yield(t, g, MU_G, 1.0) * K,
        "swapped": V.preload_at_yield(t, g, MU_K, nu) * V.torque_factor(t, MU_K, MU_G),
        "mu_G for both": F_zul * V.torque_factor(t, MU_G, MU_G),
        "N mm": 1e3 * F_zul * K,
    }
    for name, value in wrong.items():
        ans = checks.exercise_15_torque(bolt, MU_G, MU_K, float(value))
        assert not ans, name
        assert "is not it:" in ans.message, (name, ans.message)
    ans = checks.exercise_15_torque(bolt, 5.7, MU_K, F_zul * K)        # the friction angle in degrees
    assert not ans and "degrees" in ans.message


@pytest.mark.parametrize("answer", [None, "21.6", float("nan"), -21.6, [21.6], True])
def test_exercise_never_raises(bolt, answer):
    ans = checks.exercise_15_torque(bolt, MU_G, MU_K, answer)
    assert not ans and ans.message
    assert not checks.exercise_15_torque(None, MU_G, MU_K, 21.6)


# -- the slider panel -------------------------------------------------------------------
def test_bolt_panel_moves_its_lines_and_readout(bolt):
    from nutrunner_helpers.views.bolt_view import bolt_view

    panel = bolt_view(bolt, 25.0, 0.10)
    x0, y0 = panel.line_data("elastic")
    F0, text0 = float(panel.last["F"]), panel.readout.value
    panel.set(mu_G=0.14)
    assert not np.array_equal(y0, panel.line_data("elastic")[1])
    assert float(panel.last["F"]) < F0 and panel.readout.value != text0
    split = panel.last["split"]
    assert sum(bar.get_width() for bar in panel.bars) == pytest.approx(split["total"], rel=1e-12)
    with pytest.raises(KeyError):
        panel.set(mu=0.1)


# -- fuzzing thread_M8.yaml: loads physically or is refused in one line -----------------
from hypothesis import (  # noqa: E402
    HealthCheck,
    given,
    settings,
    strategies as st,  # noqa: E402
)
from test_fuzz_data import HOSTILE, UNITS, _copy, _delete, _get, _in_range, _paths, _set  # noqa: E402

FNAME = "thread_M8.yaml"
DOC = RAW
SHIPPED_TEXT = (DATA_DIR / FNAME).read_text(encoding="utf-8")


@st.composite
def _mutation(draw):
    doc = _copy(DOC)
    paths = [p for p, _ in _paths(doc) if p]
    kind = draw(st.sampled_from(["delete", "unit", "value", "value"]))
    if kind == "delete":
        path = draw(st.sampled_from(paths))
        _delete(doc, path)
    elif kind == "unit":
        path = draw(st.sampled_from([p for p in paths if p[-1] == "unit"]))
        _set(doc, path, draw(st.sampled_from(UNITS)))
    else:
        leaves = [p for p in paths if not isinstance(_get(doc, p), (dict, list)) or p[-1] == "value"]
        path = draw(st.sampled_from(leaves))
        _set(doc, path, draw(st.sampled_from(HOSTILE) | st.floats(allow_nan=True, allow_infinity=True)))
    return yaml.safe_dump(doc, allow_unicode=True), f"{kind} {path}"


@settings(max_examples=40, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(_mutation())
def test_mutated_thread_file_loads_physically_or_is_refused(data_copy, mutation):
    import time

    from nutrunner_helpers.loading.schema import QUANTITIES

    text, what = mutation
    (data_copy / FNAME).write_text(text, encoding="utf-8")
    t0 = time.process_time()
    try:
        b = load_bolt(data_copy)
    except ParameterError as exc:
        assert "\n" not in str(exc) and FNAME in str(exc), (what, str(exc))
        return
    finally:
        assert time.process_time() - t0 < 2.0, what
    objects = {"thread": b.thread, "head": b.thread, "grade": b.grade, "resilience": b.resilience}
    for section, keys in QUANTITIES[FNAME].items():
        for key, q in keys.items():
            value = (b.nu if section == "assembly" else b.published[q.attr] if section == "published"
                     else getattr(objects[section], q.attr))
            assert _in_range(q, float(value)), (what, section, key, value)
    assert b.thread.d3 < b.thread.d2 < b.thread.d and b.grade.R_p02 <= b.grade.R_m, what

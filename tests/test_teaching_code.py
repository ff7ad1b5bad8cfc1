"""The teaching code a notebook shows is the package's own law, not a second copy that can drift.

Notebook 03 promises "write a PI controller with output saturation and back-calculation
anti-windup": its ``pi_law`` cell is the controller in ten lines.  The engine holds the same law
as rows of its mode matrices.  This test takes the function from the notebook itself and checks
it against the engine on states inside and beyond both limits, drawn by hypothesis.
"""
import json
from pathlib import Path

import numpy as np
from hypothesis import given, settings, strategies as st

from nutrunner_helpers import tasks
from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers.models.simulation import LoopMode

NB = Path(__file__).resolve().parents[1] / "notebooks" / "03_speed_pi.ipynb"


def _notebook_function(name: str):
    cells = json.loads(NB.read_text())["cells"]
    src = next("".join(c["source"]) for c in cells
               if c["cell_type"] == "code" and "".join(c["source"]).startswith(f"def {name}("))
    space: dict = {}
    exec(compile(src, f"{NB.name}:{name}", "exec"), space)      # the cell defines the function only
    return space[name]


PI_LAW = _notebook_function("pi_law")
LOOP = tasks.speed_pi(load_parameters())[0].loop


@settings(max_examples=60, deadline=None)
@given(w=st.floats(-50.0, 80.0), x_i=st.floats(-60.0, 60.0))
def test_the_notebooks_pi_law_is_the_engines(w, x_i):
    c, n = LOOP.controller, LOOP.nx
    ref = float(LOOP.reference(0.0))
    e = ref - w
    u = c.kp * e + x_i
    if min(abs(u - c.u_max), abs(u - c.u_min)) < 1e-9:
        return                                                  # on a limit: either mode is right
    sat = 1 if u > c.u_max else -1 if u < c.u_min else 0
    z = np.zeros(n + 3)
    z[0], z[n], z[n + 2] = w, x_i, 1.0
    mode = LoopMode(sat, 1.0, LOOP.initial_mode(np.zeros(n)).seg)
    u_sat, dx_i = PI_LAW(e, x_i, c.kp, c.ki, c.u_min, c.u_max, c.t_track)
    scale = 1.0 + abs(c.ki * e) + abs(u) / c.t_track
    assert abs(u_sat - LOOP.signal_rows(mode)["voltage"] @ z) <= 1e-12 * (1 + abs(u))
    assert abs(dx_i - (LOOP.matrix(mode) @ z)[n]) <= 1e-12 * scale


def test_a_wrong_law_is_caught():
    """Without back-calculation the rate differs where the output is saturated."""
    c, n = LOOP.controller, LOOP.nx
    w, x_i = 0.0, 40.0                        # far above the top limit
    e = float(LOOP.reference(0.0)) - w
    z = np.zeros(n + 3)
    z[0], z[n], z[n + 2] = w, x_i, 1.0
    engine = (LOOP.matrix(LoopMode(1, 1.0, LOOP.initial_mode(np.zeros(n)).seg)) @ z)[n]
    assert abs(c.ki * e - engine) > 1.0       # the law without (u_sat - u)/T_t
    assert abs(PI_LAW(e, x_i, c.kp, c.ki, c.u_min, c.u_max, c.t_track)[1] - engine) < 1e-9

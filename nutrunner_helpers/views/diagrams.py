"""Pictures of the models: the motor circuit, its block diagram, the free-body diagram.

Drawn with schemdraw (circuit and block diagrams) and matplotlib (free-body
diagram), so they are real figures, not text.
"""
from __future__ import annotations

from .plots import NOK_COLOUR

__all__ = ["motor_circuit", "motor_block_diagram", "drivetrain_free_body"]


def motor_circuit():
    """The DC-equivalent motor: source V, R, L and the back-EMF source, coupled to J."""
    import schemdraw
    import schemdraw.elements as elm

    d = schemdraw.Drawing(show=False)
    d.config(fontsize=12, unit=2.5)
    src = d.add(elm.SourceV().up().label("$V$", loc="left"))
    d.add(elm.Resistor().right().label("$R$").label("$i$ →", loc="bottom", ofst=0.3))
    d.add(elm.Inductor2().right().label("$L$"))
    emf = d.add(elm.SourceV().down().label("$k_E\\,\\omega$", loc="right").reverse())
    d.add(elm.Line().left().tox(src.start))
    d.add(elm.Line().at(emf.center).right(1.2).linestyle("--"))
    d.add(elm.Motor().right().label("$J,\\ C_v$\n$T = k_M i$", loc="bottom"))
    return d


def motor_block_diagram():
    """Eq. (1)-(2) as summing junctions, gains and integrators (the Simulink Figure 1)."""
    import schemdraw
    from schemdraw import flow

    d = schemdraw.Drawing(show=False)
    d.config(fontsize=11, unit=1.2)
    d.add(flow.Arrow().right().label("$V$", loc="top"))
    s1 = d.add(flow.Circle(r=0.3).label("$\\Sigma$").anchor("W"))
    d.add(flow.Arrow().right(1.0).at(s1.E))
    g1 = d.add(flow.Box(w=1.1, h=0.8).label("$1/L$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(g1.E))
    i1 = d.add(flow.Box(w=1.0, h=0.8).label("$\\int$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(i1.E).label("$i$", loc="top"))
    g2 = d.add(flow.Box(w=1.1, h=0.8).label("$k_M$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(g2.E))
    s2 = d.add(flow.Circle(r=0.3).label("$\\Sigma$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(s2.E))
    g3 = d.add(flow.Box(w=1.1, h=0.8).label("$1/J$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(g3.E))
    i2 = d.add(flow.Box(w=1.0, h=0.8).label("$\\int$").anchor("W"))
    out = d.add(flow.Arrow().right(1.4).at(i2.E).label("$\\omega$", loc="top"))
    # friction feedback C_v*omega (the report's frT) into the torque sum
    d.add(flow.Line().at((out.start[0] + 0.7, out.start[1])).down(1.3))
    fr = d.add(flow.Box(w=1.1, h=0.8).label("$C_v$").anchor("E"))
    d.add(flow.Line().at(fr.W).tox(s2.S))
    d.add(flow.Arrow().toy(s2.S))
    _minus(d, s2.S, below=True)
    # back-EMF feedback k_E*omega (the report's K_e) into the voltage sum
    d.add(flow.Line().at((out.start[0] + 0.7, out.start[1])).down(2.6))
    ke = d.add(flow.Box(w=1.1, h=0.8).label("$k_E$").anchor("E"))
    d.add(flow.Line().at(ke.W).tox(s1.S))
    d.add(flow.Arrow().toy(s1.S))
    _minus(d, s1.S, below=True)
    # resistance feedback R*i into the voltage sum
    d.add(flow.Line().at((i1.E[0] + 0.4, i1.E[1])).up(1.3))
    rb = d.add(flow.Box(w=1.1, h=0.8).label("$R$").anchor("E"))
    d.add(flow.Line().at(rb.W).tox(s1.N))
    d.add(flow.Arrow().toy(s1.N))
    _minus(d, s1.N, below=False)
    return d


def _minus(d, tip, below: bool):
    """The sign of a feedback path: beside its arrowhead, outside the summing junction.

    (A label of the arrow element would sit by its middle, and for a downward arrow
    schemdraw puts it at the arrowhead, inside the circle.)
    """
    import schemdraw.elements as elm

    dy = -0.3 if below else 0.3
    d.add(elm.Label().at((tip[0] - 0.28, tip[1] + dy)).label("−", halign="center", valign="center"))


def _ground(ax, x0, x1, y, depth=0.22, vertical=False):
    """A hatched ground (or wall, ``vertical``) symbol from x0 to x1 at y."""
    from matplotlib.patches import Rectangle

    if vertical:      # a wall at x = x0 from y = x1 to y
        ax.add_patch(Rectangle((x0, x1), depth, y - x1, fc="none", ec="none", hatch="////", lw=0))
        ax.plot([x0, x0], [x1, y], "k", lw=1.4)
    else:
        ax.add_patch(Rectangle((x0, y - depth), x1 - x0, depth, fc="none", ec="none", hatch="////", lw=0))
        ax.plot([x0, x1], [y, y], "k", lw=1.4)


def _spring(ax, xa, xb, y, amp=0.13, coils=6, vertical=False):
    """A zig-zag spring from a to b (horizontal at y, or vertical at x = y)."""
    import numpy as np

    n = 2 * coils
    u = np.linspace(0, 1, n + 1)
    zig = np.array([0] + [amp if k % 2 else -amp for k in range(1, n)] + [0])
    lead = 0.12
    along = xa + (xb - xa) * (lead + (1 - 2 * lead) * u)
    along = np.concatenate([[xa], along, [xb]])
    zig = np.concatenate([[0], zig, [0]])
    if vertical:
        ax.plot(y + zig, along, "k", lw=1.2)
    else:
        ax.plot(along, y + zig, "k", lw=1.2)


def _damper(ax, xa, xb, y, w=0.16, vertical=False):
    """A dashpot from a to b (horizontal at y, or vertical at x = y)."""
    mid = (xa + xb) / 2
    cup = [(mid - 0.18, -w), (mid + 0.18, -w), (mid + 0.18, w), (mid - 0.18, w)]
    rod = [(xa, 0), (mid - 0.05, 0)]
    piston = [(mid - 0.05, -0.8 * w), (mid - 0.05, 0.8 * w)]
    back = [(mid + 0.18, 0), (xb, 0)]

    def draw(pts, **kw):
        xs, ys = zip(*pts)
        if vertical:
            ax.plot([y + v for v in ys], list(xs), "k", lw=1.2, **kw)
        else:
            ax.plot(list(xs), [y + v for v in ys], "k", lw=1.2, **kw)

    draw([cup[0], cup[1]])
    draw([cup[1], cup[2]])
    draw([cup[2], cup[3]])
    draw(rod)
    draw(piston, solid_capstyle="butt")
    draw(back)


def _torque(ax, x, y, text, color, positive=True, r=0.95, side="top", at=None):
    """A curved rotation arrow about the shaft axis at ``x`` (a half turn in front of the body)."""
    from matplotlib.patches import FancyArrowPatch

    a, b = (x, y + r), (x, y - r)
    start, end = (a, b) if positive else (b, a)
    ax.add_patch(FancyArrowPatch(start, end, connectionstyle="arc3,rad=-0.55" if positive else "arc3,rad=0.55",
                                 arrowstyle="-|>", mutation_scale=13, lw=1.5, color=color, zorder=6))
    if at is not None:           # the label elsewhere, left-aligned at ``at``
        ax.text(*at, text, ha="left", va="bottom", fontsize=10, color=color)
        return
    ty = y + r + 0.12 if side == "top" else y - r - 0.12
    ax.text(x, ty, text, ha="center", va="bottom" if side == "top" else "top", fontsize=10, color=color)


def drivetrain_free_body(ax=None):
    """Free-body diagram of the two-inertia drivetrain (the report's Figure 17).

    One body per inertia, the shaft horizontal: ``J_1`` (rotor and first gear stage,
    driven by the motor) and ``J_2`` (output spindle), joined by the gear ``n`` and
    the transmission's spring ``k_t`` and relative damper ``d_t``, which act
    *between* the bodies; the absolute joint damper ``d_j`` and the screw's
    stiffness ``k_j`` and thread friction tie ``J_2`` to the ground (the housing and
    the workpiece).  Every torque on a body is a curved rotation arrow on it: blue
    drives the positive sense of its angle, red opposes it.  The equations under the
    picture are the model's (:mod:`nutrunner_helpers.models.drivetrain`).

    Parameters
    ----------
    ax : matplotlib Axes, optional
        Where to draw; a new 8.6 × 3.9 in figure (860 px at 100 dpi) otherwise.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(8.6, 3.9), dpi=100)
    ax.set_xlim(-0.2, 12.4)
    ax.set_ylim(-1.35, 4.6)
    ax.set_aspect("equal")
    ax.axis("off")
    blue, red = "#1f5fa8", NOK_COLOUR
    y = 2.3                                               # shaft axis

    # ground: motor housing under J_1, bearing and workpiece under J_2
    _ground(ax, 0.0, 12.2, 0.25)
    # motor stator on the housing, J_1 inside it
    ax.add_patch(Rectangle((0.35, 1.05), 2.2, 2.5, fc="#eef2f7", ec="0.5", ls="--", lw=1))
    ax.plot([0.6, 0.6], [0.25, 1.05], "0.5", lw=1)
    ax.plot([2.3, 2.3], [0.25, 1.05], "0.5", lw=1)
    ax.text(0.42, 1.1, "motor", fontsize=9, color="0.35", va="bottom")
    ax.add_patch(Rectangle((1.15, 1.35), 0.6, 1.9, fc="#c9d9ee", ec="k", lw=1.2, zorder=4))
    ax.text(1.45, 3.75, "$J_1$", ha="center", fontsize=12)
    ax.text(1.45, 1.22, r"$\varphi_1$", ha="center", va="top", fontsize=10)
    # shaft J_1 -> gear
    ax.plot([1.75, 3.3], [y, y], "k", lw=2.2)
    # gear pair n : 1 (massless; its inertia is lumped into J_1)
    ax.add_patch(Rectangle((3.3, 1.85), 0.28, 0.9, fc="w", ec="k", lw=1.2))
    ax.add_patch(Rectangle((3.58, 1.45), 0.28, 1.7, fc="w", ec="k", lw=1.2))
    ax.text(3.58, 3.3, "gear $n$", ha="center", fontsize=10)
    ax.text(3.58, 1.3, r"$\varphi_1/n$", ha="center", va="top", fontsize=10)
    # transmission: k_t over d_t, in parallel between the gear and J_2
    xa, xb = 4.15, 7.15
    ax.plot([3.86, xa], [y, y], "k", lw=2.2)
    ax.plot([xa, xa], [1.75, 2.85], "k", lw=1.4)
    ax.plot([xb, xb], [1.75, 2.85], "k", lw=1.4)
    _spring(ax, xa, xb, 2.85)
    _damper(ax, xa, xb, 1.75)
    ax.text((xa + xb) / 2, 3.08, "$k_t$", ha="center", fontsize=11)
    ax.text((xa + xb) / 2, 1.5, "$d_t$ (relative)", ha="center", va="top", fontsize=10)
    ax.plot([xb, 7.5], [y, y], "k", lw=2.2)
    # J_2
    ax.add_patch(Rectangle((7.5, 1.35), 0.6, 1.9, fc="#c9d9ee", ec="k", lw=1.2, zorder=4))
    ax.text(7.8, 3.75, "$J_2$", ha="center", fontsize=12)
    # d_j: J_2 to ground (absolute)
    ax.plot([7.8, 7.8], [1.35, 1.15], "k", lw=1.2)
    _damper(ax, 1.15, 0.25, 7.8, vertical=True)
    ax.text(7.95, 0.62, "$d_j$ (absolute)", ha="left", fontsize=10)
    # screw: k_j to the workpiece (a wall), thread friction T_f on a surface
    ax.plot([8.1, 8.6], [3.15, 3.15], "k", lw=1.2)
    _spring(ax, 8.6, 11.3, 3.15, coils=5)
    _ground(ax, 11.3, 1.5, 3.5, vertical=True)
    ax.text(9.95, 3.36, "screw $k_j$", ha="center", fontsize=10)
    ax.plot([8.1, 9.4], [1.9, 1.9], "k", lw=1.2)
    ax.add_patch(Rectangle((9.4, 1.72), 0.7, 0.36, fc="w", ec="k", lw=1.2))
    ax.plot([9.3, 11.3], [1.68, 1.68], "k", lw=1.2)
    ax.text(10.15, 1.92, r"thread $\mu$", ha="left", fontsize=10)
    ax.text(8.35, 1.22, r"$\varphi_2$", ha="center", va="top", fontsize=10)

    # torques on J_1 (left of it) and on J_2 (right of it)
    _torque(ax, 0.85, y, "$k_M\\,i$", blue, positive=True, r=0.6)
    _torque(ax, 2.1, y, r"$C_v\dot\varphi_1$", red, positive=False, r=0.55, side="bottom")
    _torque(ax, 2.85, y, "$T_t/n$", red, positive=False, r=0.4)
    _torque(ax, 6.95, y, "$T_t$", blue, positive=True, r=0.35, side="bottom")
    _torque(ax, 8.45, y, r"$d_j\dot\varphi_2 + k_j\varphi_2 + T_f$", red, positive=False, r=0.3,
            at=(8.62, 2.6))

    ax.text(6.1, -0.15, r"$J_1\ddot\varphi_1 = k_M i - C_v\dot\varphi_1 - T_t/n, \qquad"
            r"J_2\ddot\varphi_2 = T_t - d_j\dot\varphi_2 - k_j\varphi_2 - T_f$", ha="center", va="top", fontsize=10)
    ax.text(6.1, -0.75, r"$T_t = k_t(\varphi_1/n-\varphi_2) + d_t(\dot\varphi_1/n-\dot\varphi_2), \qquad"
            r"T_f = \mu\,r_s\,k_s\,\frac{p}{2\pi}\,\varphi_2\,\mathrm{sign}\,\dot\varphi_2$",
            ha="center", va="top", fontsize=10)
    ax.set_title("Free-body diagram: motor side $J_1$, elastic gears, output side $J_2$ and the joint",
                 fontsize=11)
    return ax

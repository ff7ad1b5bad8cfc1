"""Pictures of the models: the motor circuit, its block diagram, the free-body diagram.

Drawn with schemdraw (circuit and block diagrams) and matplotlib (free-body
diagram), so they are real figures, not text.
"""
from __future__ import annotations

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
    emf = d.add(elm.SourceV().down().label("$K_e\\,\\omega$", loc="right").reverse())
    d.add(elm.Line().left().tox(src.start))
    d.add(elm.Line().at(emf.center).right(1.2).linestyle("--"))
    d.add(elm.Motor().right().label("$J,\\ frT$\n$T = K_m i$", loc="bottom"))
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
    g2 = d.add(flow.Box(w=1.1, h=0.8).label("$K_m$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(g2.E))
    s2 = d.add(flow.Circle(r=0.3).label("$\\Sigma$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(s2.E))
    g3 = d.add(flow.Box(w=1.1, h=0.8).label("$1/J$").anchor("W"))
    d.add(flow.Arrow().right(0.8).at(g3.E))
    i2 = d.add(flow.Box(w=1.0, h=0.8).label("$\\int$").anchor("W"))
    out = d.add(flow.Arrow().right(1.4).at(i2.E).label("$\\omega$", loc="top"))
    # friction feedback frT*omega into the torque sum
    d.add(flow.Line().at((out.start[0] + 0.7, out.start[1])).down(1.3))
    fr = d.add(flow.Box(w=1.1, h=0.8).label("$frT$").anchor("E"))
    d.add(flow.Line().at(fr.W).tox(s2.S))
    d.add(flow.Arrow().toy(s2.S).label("−", loc="left"))
    # back-EMF feedback Ke*omega into the voltage sum
    d.add(flow.Line().at((out.start[0] + 0.7, out.start[1])).down(2.6))
    ke = d.add(flow.Box(w=1.1, h=0.8).label("$K_e$").anchor("E"))
    d.add(flow.Line().at(ke.W).tox(s1.S))
    d.add(flow.Arrow().toy(s1.S).label("−", loc="left"))
    # resistance feedback R*i into the voltage sum
    d.add(flow.Line().at((i1.E[0] + 0.4, i1.E[1])).up(1.3))
    rb = d.add(flow.Box(w=1.1, h=0.8).label("$R$").anchor("E"))
    d.add(flow.Line().at(rb.W).tox(s1.N))
    d.add(flow.Arrow().toy(s1.N).label("−", loc="left"))
    return d


def drivetrain_free_body(ax=None):
    """Free-body diagram of the two-inertia drivetrain (the report's Figure 17)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.4))
    ax.set_xlim(0, 12)
    ax.set_ylim(-0.4, 3.6)
    ax.axis("off")

    def box(x, text, w=1.6):
        ax.add_patch(Rectangle((x, 1.0), w, 1.4, fc="#dde7f3", ec="k"))
        ax.text(x + w / 2, 1.7, text, ha="center", va="center", fontsize=11)

    def arrow(x0, x1, y, text, color="k"):
        ax.add_patch(FancyArrowPatch((x0, y), (x1, y), arrowstyle="-|>", mutation_scale=14, color=color))
        ax.text((x0 + x1) / 2, y + 0.12, text, ha="center", va="bottom", fontsize=10, color=color)

    box(0.6, "$J_1$\nmotor side")
    ax.text(3.3, 1.7, "gear $n$", ha="center", va="center", fontsize=11,
            bbox=dict(boxstyle="circle", fc="w", ec="k"))
    # spring and damper of the transmission
    xs = [4.2 + 0.25 * k for k in range(13)]
    ys = [2.05 + (0.15 if k % 2 else -0.15) * (0 < k < 12) for k in range(13)]
    ax.plot(xs, ys, "k", lw=1.2)
    ax.text(5.7, 2.45, "$k_t$", ha="center")
    ax.plot([4.2, 5.2], [1.3, 1.3], "k", lw=1.2)
    ax.add_patch(Rectangle((5.2, 1.12), 0.6, 0.36, fc="w", ec="k"))
    ax.plot([5.5, 7.2], [1.3, 1.3], "k", lw=1.2)
    ax.text(5.5, 0.85, "$d_t$ (relative)", ha="center", fontsize=10)
    box(7.2, "$J_2$\noutput")
    ax.plot([8.8, 10.0], [1.7, 1.7], "k", lw=1.2)
    ax.add_patch(Rectangle((10.0, 1.3), 1.2, 0.8, fc="#f3e4dd", ec="k"))
    ax.text(10.6, 1.7, "screw\n$k_j,\\ \\mu F r_s$", ha="center", va="center", fontsize=9)
    ax.text(9.4, 0.95, "$d_j$ (absolute)", ha="center", fontsize=10)
    arrow(0.0, 0.6, 1.7, "$T_m$", "#1f5fa8")
    arrow(2.6, 2.2, 2.8, "$(T_{Kt}+T_{dt})/n$", "#b42318")
    arrow(6.6, 7.2, 2.8, "$T_{Kt}+T_{dt}$", "#1f5fa8")
    arrow(9.6, 9.0, 2.8, "$T_{dj}+k_j\\varphi_2+T_f$", "#b42318")
    ax.text(1.4, 0.55, "$\\varphi_1,\\ \\dot\\varphi_1$", ha="center", fontsize=11)
    ax.text(8.0, 0.55, "$\\varphi_2,\\ \\dot\\varphi_2$", ha="center", fontsize=11)
    ax.set_title("Free-body diagram: motor side $J_1$, elastic gears, output side $J_2$ and the joint")
    return ax

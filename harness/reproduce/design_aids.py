"""`harness reproduce design-aids`: the DF-MRAC bound/rate trade-off of Figures 32-33."""

from __future__ import annotations

from pathlib import Path

from controllers.dfmrac_bounds import BoundPoint, figure_curves
from harness.reproduce.scenario import ClaimCheck

CURVE_TAU = 0.01        # s, the DF-MRAC delay in (97); the seed does not print it (chosen)
FIG32 = (0.01, 0.02, 0.03)
FIG33 = (0.1, 0.2, 0.3)


def curves() -> dict[float, list[BoundPoint]]:
    return {**figure_curves(FIG32, CURVE_TAU), **figure_curves(FIG33, CURVE_TAU)}


def checks(c: dict[float, list[BoundPoint]]) -> list[ClaimCheck]:
    out = []
    rising = all(pts[-1].ultimate_bound > pts[0].ultimate_bound for pts in c.values())
    faster = all(pts[-1].convergence_rate > pts[0].convergence_rate for pts in c.values())
    out.append(ClaimCheck(
        claim="increasing kappa_2 increases the ultimate bound (Figure 32)", holds=rising,
        evidence="r/delta* at kappa_2 = 1 -> 10: " + ", ".join(
            f"k1={k:g}: {p[0].ultimate_bound:.3g}->{p[-1].ultimate_bound:.3g}"
            for k, p in c.items())))
    out.append(ClaimCheck(
        claim="increasing kappa_2 increases the convergence rate (Figure 32)", holds=faster,
        evidence="c_r at kappa_2 = 1 -> 10: " + ", ".join(
            f"k1={k:g}: {p[0].convergence_rate:.3g}->{p[-1].convergence_rate:.3g}"
            for k, p in c.items())))
    lower = all(a.ultimate_bound > b.ultimate_bound for a, b in zip(c[0.01], c[0.03],
                                                                   strict=True))
    out.append(ClaimCheck(
        claim="kappa_1 0.01 -> 0.03 reduces the bound for every kappa_2 in [1, 10]",
        holds=lower, evidence=f"at kappa_2 = 1: {c[0.01][0].ultimate_bound:.4g} vs "
                              f"{c[0.03][0].ultimate_bound:.4g}"))
    reverse = all(a.ultimate_bound < b.ultimate_bound for a, b in zip(c[0.1], c[0.3],
                                                                     strict=True))
    out.append(ClaimCheck(
        claim="kappa_1 0.1 -> 0.3 reverses that trend (bound grows) (Figure 33)",
        holds=reverse, evidence=f"at kappa_2 = 1: {c[0.1][0].ultimate_bound:.4g} vs "
                                f"{c[0.3][0].ultimate_bound:.4g}"))
    return out


def text(c: dict[float, list[BoundPoint]], cks: list[ClaimCheck]) -> str:
    lines = ["== design-aids (seed Section 4.3, eqs 97, 104, 107-109; Figures 32-33)",
             f"   lambda_max(P~) = 2, lambda_min(P~) = lambda_min(Q_m) = 1, delta* = 1, "
             f"eta = eta*, tau = {CURVE_TAU:g} s (chosen)",
             f"{'kappa_1':>8} {'kappa_2':>8} {'eta*':>8} {'r/delta*':>10} {'c_r':>10}"]
    for k1, pts in c.items():
        for p in pts[::9]:
            lines.append(f"{k1:>8g} {p.kappa2:>8.3g} {p.eta:>8.4g} {p.ultimate_bound:>10.4g} "
                         f"{p.convergence_rate:>10.4g}")
    lines.append("seed claims:")
    lines += [f"[{'HOLDS' if k.holds else 'DOES NOT HOLD'}] {k.claim}\n      {k.evidence}"
              for k in cks]
    return "\n".join(lines)


def plot(c: dict[float, list[BoundPoint]], out_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, group, title in ((axes[0], FIG32, "Figure 32"), (axes[1], FIG33, "Figure 33")):
        for k1 in group:
            pts = c[k1]
            ax.plot([p.convergence_rate for p in pts], [p.ultimate_bound for p in pts],
                    label=f"kappa_1 = {k1:g}")
        ax.set_xlabel("c_r (104)")
        ax.set_ylabel("r / delta* (97)")
        ax.set_title(f"{title}: kappa_2 in [1, 10]")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "design-aids.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

"""Text tables and plots of a scenario's results (matplotlib, Agg backend, files only)."""

from __future__ import annotations

from pathlib import Path

from harness.reproduce.scenario import ClaimCheck, Results, Scenario


def results_table(results: Results) -> str:
    """Per (case, law): RMS tracking error, peak error, RMS control and RMS control rate."""
    header = (f"{'case':<30} {'law':<28} {'RMS e':>10} {'max |e|':>10} {'RMS u':>10} "
              f"{'RMS du/dt':>11}  note")
    lines = [header, "-" * len(header)]
    for (case, law), r in results.items():
        m = r.metrics
        note = f"diverged at t = {r.diverged_at:.2f} s" if r.diverged_at is not None else ""
        lines.append(f"{case:<30} {law:<28} {m['rms_error']:>10.4g} {m['max_error']:>10.4g} "
                     f"{m['rms_u']:>10.4g} {m['rms_du']:>11.4g}  {note}")
    return "\n".join(lines)


def claims_table(checks: list[ClaimCheck]) -> str:
    lines = []
    for c in checks:
        lines.append(f"[{'HOLDS' if c.holds else 'DOES NOT HOLD'}] {c.claim}\n      {c.evidence}")
    return "\n".join(lines)


def scenario_text(scenario: Scenario, results: Results, checks: list[ClaimCheck]) -> str:
    head = (f"== {scenario.name} (seed Section {scenario.section}): {scenario.summary}\n"
            f"   integration: {scenario.method}, dt = {scenario.dt:g} s")
    choices = "\n".join(f"   chosen: {c}" for c in scenario.choices)
    return "\n".join([head, choices, results_table(results), "seed claims:",
                      claims_table(checks)])


def plot_scenario(scenario: Scenario, results: Results, out_dir: Path) -> Path:
    """One figure per scenario: tracked output vs reference, and control, per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(case for case, _ in results))
    fig, axes = plt.subplots(len(cases), 2, figsize=(12, 2.6 * len(cases)), squeeze=False)
    for row, case in enumerate(cases):
        ax_y, ax_u = axes[row]
        first = True
        for (c, law), r in results.items():
            if c != case:
                continue
            if first:
                ax_y.plot(r.t, r.y_ref, "k--", lw=1.0, label="reference model")
                first = False
            ax_y.plot(r.t, r.y, lw=0.9, label=law)
            ax_u.plot(r.t, r.u, lw=0.9, label=law)
        ax_y.set_title(f"{case}: tracked output", fontsize=9)
        ax_u.set_title(f"{case}: control", fontsize=9)
        ax_y.legend(fontsize=7)
        for ax in (ax_y, ax_u):
            ax.grid(True, alpha=0.3)
            ax.set_xlabel("t (s)", fontsize=8)
    fig.suptitle(f"{scenario.name} (seed Section {scenario.section})")
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{scenario.name}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

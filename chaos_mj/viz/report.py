"""The reproduction report: each claim of the paper, the numbers of our runs, and a verdict.

Everything is read from the run directories that `chaos-mj reproduce` wrote (metrics.csv,
lyapunov.csv, trajectories.json); nothing here is hard-coded from a particular result.
Each claim has one stated test, applied per seed; a claim "holds" on a seed when the test
passes there, and the report says on how many of the seeds it held.

Windows: "first"/"last" compare the means over the first and the last w episodes of a phase,
w = min(100, episodes // 3) (at least 1); Lyapunov "start"/"end" average the first and last
m measurements of a phase, m = min(3, measurements // 2) (at least 1).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from chaos_mj.analysis.closed_loop import read_lyapunov
from chaos_mj.training import read_metrics

TRAJECTORIES_JSON = "trajectories.json"
DECREASE = 0.9
"""'Decreases' means the later mean is below DECREASE times the earlier one."""


# ---------------------------------------------------------------------------- evidence

@dataclasses.dataclass
class Phase:
    """One training phase of one seed: its metrics and Lyapunov rows (episodes of the phase)."""

    metrics: list[dict]
    lyapunov: list[dict]

    def window(self) -> int:
        return max(1, min(100, len(self.metrics) // 3))

    def first(self, column: str) -> float:
        return float(np.mean([r[column] for r in self.metrics[:self.window()]]))

    def last(self, column: str) -> float:
        return float(np.mean([r[column] for r in self.metrics[-self.window():]]))

    def le(self, which: str, column: str = "le_closed_loop") -> float:
        rows = self.lyapunov
        if not rows:
            return float("nan")
        m = max(1, min(3, len(rows) // 2))
        chosen = rows[:m] if which == "start" else rows[-m:]
        return float(np.mean([r[column] for r in chosen]))


@dataclasses.dataclass
class SeedEvidence:
    seed: int
    learn: Phase
    change: Phase
    trajectories: dict
    """{"before": summary, "middle": ..., "after": ..., "change_start": ..., "change_end": ...}
    with summary = analysis.summarise_trajectories(...) plus "episode"."""


def read_seed(seed: int, seed_dir: Path) -> SeedEvidence:
    seed_dir = Path(seed_dir)

    def phase(name):
        run_dir = seed_dir / name
        lyapunov = read_lyapunov(run_dir) if (run_dir / "lyapunov.csv").exists() else []
        return Phase(read_metrics(run_dir), lyapunov)

    trajectories = json.loads((seed_dir / TRAJECTORIES_JSON).read_text())
    return SeedEvidence(seed, phase("learn"), phase("change"), trajectories)


# ---------------------------------------------------------------------------- claims

@dataclasses.dataclass
class Claim:
    key: str
    paper: str
    """What the paper states."""
    test: str
    """How we test it, in one line."""
    figure: str
    results: list[tuple[int, bool, str]] = dataclasses.field(default_factory=list)
    """(seed, held, the numbers)."""

    @property
    def held(self) -> int:
        return sum(ok for _, ok, _ in self.results)


def _decreased(before: float, after: float) -> bool:
    return after < DECREASE * before


def evaluate(evidence: list[SeedEvidence], figures: dict[str, str]) -> list[Claim]:
    """Apply every claim's test to every seed."""
    claims = [
        Claim("steps", "Steps to the goal decrease with learning (Fig. 6a).",
              f"mean steps of the last w episodes < {DECREASE} x those of the first w",
              figures["learning_curve"]),
        Claim("trajectories", "Before learning the robot wanders almost randomly; after "
              "learning it reaches the goal while avoiding the obstacle (Fig. 6b, 6c).",
              "on the 8 fixed layouts after learning: goal reached in >= 6, in under half the "
              "mean steps of before, obstacle touched in <= 2", figures["trajectories"]),
        Claim("le_decreases", "The Lyapunov exponent decreases gradually with learning (Fig. 6d).",
              "one-step whole-system exponent (the paper's measure): end of learning < start",
              figures["lyapunov"]),
        Claim("le_positive", "... but stays above 0: the chaotic property is kept (Fig. 6d).",
              "one-step whole-system exponent (the paper's measure) at the end of learning > 0",
              figures["lyapunov"]),
        Claim("le_positive_benettin", "(same claim, tested on the largest exponent)",
              "renormalised multi-step (Benettin) exponent at the end of learning > 0",
              figures["lyapunov"]),
        Claim("exploration", "Exploration decreases by itself as learning goes on (no schedule).",
              f"mean |output change| a step: last w episodes < {DECREASE} x first w",
              figures["exploration"]),
        Claim("saturation", "Hidden neurons come to sit near +-0.5 after learning.",
              "fraction of saturated hidden units (|x| > 0.45): last w episodes > first w",
              figures["exploration"]),
        Claim("le_rises", "When the environment changes, the Lyapunov exponent rises again "
              "(IJCNN 2015, cited in the paper).",
              "mean one-step exponent over the first half of re-learning > the end of learning",
              figures["lyapunov"]),
        Claim("exploration_rises", "Exploration rises again after the change (the same mechanism "
              "as its decrease).",
              "mean |output change|: first w episodes after the change > last w before it",
              figures["exploration"]),
        Claim("relearns", "The changed task is learned again.",
              f"after the change: mean steps of the last w episodes < {DECREASE} x the first w",
              figures["learning_curve"]),
    ]
    by_key = {c.key: c for c in claims}
    for e in evidence:
        for key, (ok, text) in _seed_results(e).items():
            by_key[key].results.append((e.seed, ok, text))
    return claims


def _seed_results(e: SeedEvidence) -> dict[str, tuple[bool, str]]:
    learn, change, trajs = e.learn, e.change, e.trajectories
    wl, wc = learn.window(), change.window()
    out = {}

    steps0, steps1 = learn.first("steps"), learn.last("steps")
    success0, success1 = learn.first("reached"), learn.last("reached")
    out["steps"] = (_decreased(steps0, steps1),
                    f"steps {steps0:.0f} -> {steps1:.0f} (first/last {wl}); success "
                    f"{success0:.2f} -> {success1:.2f}")

    before, after = trajs["before"], trajs["after"]
    ok = (after["reached"] >= 6 and after["mean_steps"] < 0.5 * before["mean_steps"]
          and after["touched"] <= 2)
    out["trajectories"] = (ok, f"goal reached {before['reached']}/8 (ep {before['episode']}) -> "
                               f"{after['reached']}/8 (ep {after['episode']}); mean steps "
                               f"{before['mean_steps']:.0f} -> {after['mean_steps']:.0f}; "
                               f"obstacle touched in {before['touched']} -> {after['touched']}")

    le0, le1 = learn.le("start"), learn.le("end")
    b0, b1 = learn.le("start", "le_benettin"), learn.le("end", "le_benettin")
    out["le_decreases"] = (le1 < le0, f"{le0:+.3f} -> {le1:+.3f} (Benettin {b0:+.3f} -> {b1:+.3f})")
    lowest = min((r["le_closed_loop"] for r in learn.lyapunov), default=float("nan"))
    out["le_positive"] = (le1 > 0, f"start {le0:+.3f}, end {le1:+.3f}, lowest during "
                                   f"learning {lowest:+.3f}")
    lowest_b = min((r["le_benettin"] for r in learn.lyapunov), default=float("nan"))
    out["le_positive_benettin"] = (b1 > 0, f"start {b0:+.3f}, end {b1:+.3f}, lowest during "
                                           f"learning {lowest_b:+.3f}")

    ch0, ch1 = learn.first("mean_output_change"), learn.last("mean_output_change")
    out["exploration"] = (_decreased(ch0, ch1), f"{ch0:.4f} -> {ch1:.4f}")
    sat0, sat1 = learn.first("hidden_saturation"), learn.last("hidden_saturation")
    out["saturation"] = (sat1 > sat0, f"{sat0:.3f} -> {sat1:.3f}")

    half = max(1, len(change.metrics) // 2)
    during = [r["le_closed_loop"] for r in change.lyapunov if 0 < r["episode"] <= half] or [
        r["le_closed_loop"] for r in change.lyapunov if r["episode"] > 0]
    at_change = next((r["le_closed_loop"] for r in change.lyapunov if r["episode"] == 0),
                     float("nan"))
    le_during = float(np.mean(during)) if during else float("nan")
    out["le_rises"] = (bool(le_during > le1),
                       f"end of learning {le1:+.3f}; at the change {at_change:+.3f}; "
                       f"first half of re-learning {le_during:+.3f}")

    after_change = change.first("mean_output_change")
    out["exploration_rises"] = (after_change > ch1, f"last {wl} before {ch1:.4f} -> "
                                                    f"first {wc} after {after_change:.4f}")

    s0, s1 = change.first("steps"), change.last("steps")
    cs, ce = trajs["change_start"], trajs["change_end"]
    out["relearns"] = (_decreased(s0, s1),
                       f"steps {s0:.0f} -> {s1:.0f} (before the change {steps1:.0f}); fixed "
                       f"layouts: goal {cs['reached']}/8 -> {ce['reached']}/8, obstacle touched "
                       f"in {cs['touched']} -> {ce['touched']}")
    return out


# ---------------------------------------------------------------------------- markdown

def render(claims: list[Claim], setup: dict, figures: dict[str, str]) -> str:
    """The report as Markdown; `setup` holds the run parameters and wall time."""
    n = len(setup["seeds"])
    lines = [
        "# Reproduction of Shibata & Goto (RLDM 2017), Fig. 6",
        "",
        f"Seeds {', '.join(map(str, setup['seeds']))}; {setup['episodes']} learning episodes, "
        f"then the environment changed ({setup['change_text']}) and {setup['change_episodes']} "
        f"more episodes of the same agent. Agent `{setup['agent']}`, preset `{setup['preset']}`"
        f"{', overrides ' + setup['agent_options'] if setup['agent_options'] else ''}; task "
        f"options {setup['task_text']}. Wall time {setup['wall_minutes']:.1f} min "
        f"({setup['workers']} worker(s)).",
        "",
        "Command: `" + setup["command"] + "`",
        "",
        "## Claims",
        "",
        "| # | the paper says | our test | figure | held on |",
        "|---|---|---|---|---|",
    ]
    for i, c in enumerate(claims, 1):
        verdict = "all seeds" if c.held == n else ("no seed" if c.held == 0 else
                                                    f"{c.held} of {n} seeds")
        lines.append(f"| {i} | {_cell(c.paper)} | {_cell(c.test)} | "
                     f"[{Path(c.figure).name}]({c.figure}) | **{verdict}** |")
    lines += ["", "## Numbers per seed", ""]
    for i, c in enumerate(claims, 1):
        lines.append(f"{i}. **{c.paper}**")
        for seed, ok, text in c.results:
            lines.append(f"   - seed {seed}: {'holds' if ok else 'does NOT hold'}: {text}")
    failed = [c for c in claims if c.held < n]
    lines += ["", "## What did not hold", ""]
    if failed:
        for c in failed:
            seeds = [str(s) for s, ok, _ in c.results if not ok]
            lines.append(f"- {c.paper} Not on seed(s) {', '.join(seeds)} (see the numbers above).")
    else:
        lines.append("Every claim held on every seed run.")
    lines += ["", "## Figures", ""]
    for label, path in figures.items():
        if label != "trajectories":
            lines += [f"![{label}]({path})", ""]
    for path in setup["trajectory_figures"]:
        lines += [f"![trajectories]({path})", ""]
    lines += [
        "## How it was measured",
        "",
        "- Steps, success, exploration (`mean_output_change`: mean |o_t - o_t-1| a step) and "
        "hidden saturation (fraction of hidden units with |x| > 0.45) come from each run's "
        "`metrics.csv`; first/last compare the first and last w episodes of a phase, "
        "w = min(100, episodes / 3).",
        "- Lyapunov exponent (`lyapunov.csv`, every "
        f"{setup['lyapunov_every']} episodes, on copies; see docs/reproduction.md): 64 fixed "
        "layouts (goal at 8 bearings x obstacle at 8 places); in each, the copy acts "
        f"{setup['lyapunov']['warmup_steps']} steps (learn=False), then its internal state u "
        f"is perturbed by d_before = {setup['lyapunov']['d_before']:g} and the whole system "
        "(action, robot, sensors, network) runs one step; the exponent is the mean of "
        "ln(d_after / d_before). Benettin: the same map renormalised over "
        f"{setup['lyapunov']['benettin_steps']} steps in 8 of the layouts. Start/end average "
        "the first/last 3 measurements of a phase.",
        "- Trajectories: rollouts with learn=False from the saved checkpoints on 8 fixed "
        "layouts (goal at 8 bearings, obstacle just right of the straight path), drawn in the "
        "robot's starting frame.",
        f"- 'Decreases' means below {DECREASE} x the earlier value.",
        "",
    ]
    return "\n".join(lines)


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")

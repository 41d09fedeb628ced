"""The paper's experiments (``contourlab paper``): its line and circle at 30 m/min on the
matched and mismatched X-Y table, under every controller, plus the same on a realistic
machine and the weight sweep of the paper's Fig. 8.

:func:`run_paper` simulates everything and returns a :class:`PaperResult` (the runs and their
metrics); :func:`paper_table` and :func:`realistic_table` format it, :func:`write_figures`
draws the PNGs:

``fig4_line_paper-xy.png`` .. ``fig7_circle_paper-xy-mismatch.png``
    As the paper's Figs. 4-7: the path with the contour error magnified, P against the RHC
    (both estimators), and the contour error over time of every controller.
``fig8_weight_sweep.png``
    As Fig. 8: the circle's contour error over time for several Q = S (R = 1), with each
    estimator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .controllers import DEFAULT_INTEGRAL, DEFAULT_R, ControllerSpec, rhc_settings
from .machine import Machine

#: The paper's two programs, as shipped in ``gcode/paper``.
PROGRAMS = ("line", "circle")
#: The paper's two machines.
MACHINES = ("paper-xy", "paper-xy-mismatch")
#: The realistic machine of the second table.
REALISTIC_MACHINE = "paper-xy-realistic"
#: Every controller, rhc once per estimator.
SPECS = (
    ControllerSpec("p"),
    ControllerSpec("pff"),
    ControllerSpec("ccc"),
    ControllerSpec("rhc", "reference"),
    ControllerSpec("rhc", "foot"),
)
#: The realistic table adds the RHC with integral action (friction and the step load are
#: what it is for).
REALISTIC_SPECS = SPECS + (ControllerSpec("rhc", "foot", integral=DEFAULT_INTEGRAL),)
#: Fig. 8: Q = S values of the sweep, 1/mm^2 (R = DEFAULT_R), on the matched circle.
SWEEP_WEIGHTS = (1.0, 10.0, 100.0, 1000.0, 2000.0)
SWEEP_MACHINE = "paper-xy"

def program_file(name: str) -> Path:
    """The paper program ``line`` or ``circle``: ``gcode/paper/<name>.nc`` of the source tree
    this package sits in, else the copy a wheel installs beside the package."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parents[1] / "gcode" / "paper" / f"{name}.nc", here / "programs" / "paper" / f"{name}.nc"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"paper program {name}.nc is not installed")


def load_program(name: str):
    """The paper program ``line`` or ``circle``, parsed (the axes start at rest at 0, 0)."""
    from .gcode import parse_file

    return parse_file(program_file(name), start=(0.0, 0.0, 0.0))


@dataclass
class PaperRun:
    """One simulated experiment: which program, machine and controller, and its run."""

    experiment: str  # "paper", "realistic" or "sweep"
    program: str
    machine: str
    spec: ControllerSpec
    run: object  # contourlab.simulation.Run

    @property
    def label(self) -> str:
        """Controller label as the tables print it (``rhc-foot+I`` with integral action)."""
        return self.spec.label + ("+I" if self.spec.integral else "")

    def to_dict(self) -> dict:
        """The run's metrics object for ``--json``, naming program, machine and controller."""
        d = self.run.metrics.to_dict()
        d.update(experiment=self.experiment, program=f"paper/{self.program}.nc", machine=self.machine,
                 controller=self.spec.name, estimator=self.spec.estimator)
        if self.spec.name == "rhc":
            st = rhc_settings(self.spec)
            d.update(horizon=st["horizon"], q=st["q"], s=st["s"], r=st["r"], integral=st["integral"])
        return d


@dataclass
class PaperResult:
    """Every run of ``contourlab paper``, with the planned programs for the figures."""

    runs: list[PaperRun] = field(default_factory=list)
    planned: dict = field(default_factory=dict)  # (program, machine) -> PlannedPath

    def select(self, experiment: str, program: str | None = None, machine: str | None = None) -> list[PaperRun]:
        return [r for r in self.runs if r.experiment == experiment and (program is None or r.program == program)
                and (machine is None or r.machine == machine)]

    def steady(self, program: str, machine: str, label: str, experiment: str = "paper") -> float:
        """Steady max contour error (mm) of one run, by its table label."""
        for r in self.select(experiment, program, machine):
            if r.label == label:
                return r.run.metrics.contour_error_max_steady_mm
        raise KeyError((experiment, program, machine, label))


def run_paper(*, realistic: bool = True, sweep: bool = True, keep: bool = True, progress=None) -> PaperResult:
    """Simulate the paper's experiments (and the realistic table and Fig. 8's sweep).

    Parameters
    ----------
    realistic, sweep : bool
        Include the realistic-machine runs and the weight sweep.
    keep : bool
        Keep the runs' arrays (needed for the figures).
    progress : callable(str), optional
        Called with a short description before every run.

    Returns
    -------
    PaperResult
    """
    from .planner import plan
    from .simulation import simulate

    result = PaperResult()
    programs = {name: load_program(name) for name in PROGRAMS}

    def do(experiment, prog, machine_name, spec):
        key = (prog, machine_name)
        if key not in result.planned:
            result.planned[key] = plan(programs[prog], Machine.preset(machine_name))
        if progress:
            progress(f"{experiment}: {prog} on {machine_name} under {spec.label}")
        run = simulate(result.planned[key], spec, keep=keep)
        result.runs.append(PaperRun(experiment, prog, machine_name, spec, run))

    for prog in PROGRAMS:
        for machine_name in MACHINES:
            for spec in SPECS:
                do("paper", prog, machine_name, spec)
    if realistic:
        for prog in PROGRAMS:
            for spec in REALISTIC_SPECS:
                do("realistic", prog, REALISTIC_MACHINE, spec)
    if sweep:
        for estimator in ("reference", "foot"):
            for w in SWEEP_WEIGHTS:
                do("sweep", "circle", SWEEP_MACHINE, ControllerSpec("rhc", estimator, q=w, s=w, r=DEFAULT_R))
    return result


#: Contour errors below this (mm) are rounding noise of an exact result (the matched line,
#: where every controller tracks the path exactly): printed as such, and not divided.
NOISE_FLOOR_MM = 1e-9


def _fmt(x: float) -> str:
    if x < NOISE_FLOOR_MM:
        return "<1e-9"
    return f"{x:.3g}" if x >= 1e-3 else f"{x:.2e}"


def _ratio(a: float, b: float) -> str:
    if a < NOISE_FLOOR_MM and b < NOISE_FLOOR_MM:
        return "-"
    if b < NOISE_FLOOR_MM:
        return "inf"
    r = a / b
    return f"{r:.0f}x" if r >= 10 else f"{r:.2g}x"


def paper_table(result: PaperResult) -> str:
    """Steady contour error (mm) of every controller on the four paper experiments, and the
    ratios the paper reports (P over RHC) plus pff over rhc-foot."""
    labels = [s.label for s in SPECS]
    headers = ["program", "machine"] + labels + ["p/rhc-ref", "p/rhc-foot", "pff/rhc-foot"]
    rows = []
    for prog in PROGRAMS:
        for machine_name in MACHINES:
            e = {lab: result.steady(prog, machine_name, lab) for lab in labels}
            rows.append([prog, machine_name] + [_fmt(e[lab]) for lab in labels]
                        + [_ratio(e["p"], e["rhc-reference"]), _ratio(e["p"], e["rhc-foot"]),
                           _ratio(e["pff"], e["rhc-foot"])])
    title = ("paper experiments (30 m/min): steady contour error, mm "
             "(max over the second half of the feed moves)")
    return title + "\n" + _grid(headers, rows)


def realistic_table(result: PaperResult) -> str:
    """Steady and overall max contour error (mm) and peak command (V) on the realistic machine."""
    headers = ["program", "controller", "steady mm", "max mm", "rms mm", "command max V", "p/this"]
    rows = []
    for prog in PROGRAMS:
        runs = result.select("realistic", prog, REALISTIC_MACHINE)
        p = next(r.run.metrics.contour_error_max_steady_mm for r in runs if r.label == "p")
        for r in runs:
            m = r.run.metrics
            rows.append([prog, r.label, _fmt(m.contour_error_max_steady_mm), _fmt(m.contour_error_max_mm),
                         _fmt(m.contour_error_rms_mm), f"{m.command_max_v:.3g}",
                         _ratio(p, m.contour_error_max_steady_mm)])
    title = (f"realistic machine ({REALISTIC_MACHINE}: encoder 1/1200 mm, +-10 V, Coulomb friction, "
             "Y step load; +I = integral action)")
    return title + "\n" + _grid(headers, rows)


def sweep_table(result: PaperResult) -> str:
    """Fig. 8's sweep as numbers: steady contour error per Q = S and estimator."""
    headers = ["Q = S (1/mm^2)"] + [f"rhc-{e}" for e in ("reference", "foot")]
    rows = []
    runs = result.select("sweep")
    for w in SWEEP_WEIGHTS:
        cells = [f"{w:g}"]
        for est in ("reference", "foot"):
            r = next(x for x in runs if x.spec.estimator == est and x.spec.q == w)
            cells.append(_fmt(r.run.metrics.contour_error_max_steady_mm))
        rows.append(cells)
    return (f"weight sweep (Fig. 8): circle on {SWEEP_MACHINE}, R = {DEFAULT_R:g} 1/V^2, steady contour error, mm\n"
            + _grid(headers, rows))


def _grid(headers, rows) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    text_cols = {i for i, h in enumerate(headers) if h in ("program", "machine", "controller")}

    def line(cells):
        return "  ".join(c.ljust(w) if i in text_cols else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows])


def write_figures(result: PaperResult, out_dir) -> list[Path]:
    """The PNGs of Figs. 4-8 in ``out_dir`` (created); returns their paths."""
    from .plots import plot_runs

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    number = 4
    for prog in PROGRAMS:
        for machine_name in MACHINES:
            runs = {r.label: r.run for r in result.select("paper", prog, machine_name)}
            shown = [lab for lab in ("p", "rhc-reference", "rhc-foot") if lab in runs]
            path = out / f"fig{number}_{prog}_{machine_name}.png"
            plot_runs(path, result.planned[(prog, machine_name)], [runs[lab] for lab in shown], names=shown,
                      title=f"Fig. {number}: {prog} at 30 m/min on {machine_name}, P against RHC")
            written.append(path)
            number += 1
    if result.select("sweep"):
        path = out / "fig8_weight_sweep.png"
        _plot_sweep(result, path)
        written.append(path)
    return written


def _plot_sweep(result: PaperResult, path: Path, dpi: int = 120) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .output import write_atomic

    fig = Figure(figsize=(11, 4.2), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, sharey=True)
    fig.suptitle(f"Fig. 8: circle contour error for several Q = S (R = {DEFAULT_R:g} 1/V^2) on {SWEEP_MACHINE}")
    p_run = next((r.run for r in result.select("paper", "circle", SWEEP_MACHINE) if r.label == "p"), None)
    for ax, est in zip(axes, ("reference", "foot")):
        if p_run is not None:
            ax.plot(p_run.t, np.maximum(p_run.contour_error, 1e-7), color="0.5", lw=0.9, label="p")
        for r in result.select("sweep"):
            if r.spec.estimator != est:
                continue
            ax.plot(r.run.t, np.maximum(r.run.contour_error, 1e-7), lw=0.9, label=f"Q = S = {r.spec.q:g}")
        ax.set_yscale("log")
        if p_run is not None and np.any(p_run.extra.get("feed_move", [])):
            # The circle itself (the rapid and the dwell before it are not the experiment).
            t_move = p_run.t[p_run.extra["feed_move"]]
            ax.set_xlim(t_move[0] - 0.05, t_move[-1] + 0.01)
        ax.set_title(f"rhc-{est}", fontsize=10)
        ax.set_xlabel("time (s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("contour error (mm)")

    def write(tmp):
        fig.savefig(tmp, format="png", dpi=dpi)

    write_atomic(path, write)

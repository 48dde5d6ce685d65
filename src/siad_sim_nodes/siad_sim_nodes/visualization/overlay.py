"""Several recorded runs in one Rerun recording (`siad-sim replay RUN_A RUN_B ...`,
`siad-sim compare RUN_A RUN_B --rerun OUT.rrd`).

Each run keeps the entity tree of a single replay (series.py) under its own prefix
`/runs/<name>` and draws every line in its own colour (PALETTE, in argument order); <name> is the
run folder's name (the bag folder's parent, or the .mcap file's stem), made unique and
entity-safe. Shared views:

    /overlay/alpha_mach/...          alpha against Mach of every run (true alpha, markers
                                     labelled "<name>: ..."), the limit, and the Mach range after
                                     every run's parachute command hatched as outside the model
    /overlay/differences             TextDocument: per run M_alpha=10, the commands (step, sim
                                     time, true Mach, reason), peak |alpha|; against the first
                                     run the differences of those and max |alpha_a - alpha_b|
                                     over the steps both have
"""

from __future__ import annotations

import hashlib
import math
import re
import uuid

import numpy as np

from ..recording import BagReader as Bag
from . import series as S
from .blueprint import overlay_blueprint

ALPHA_MACH_ALL = "/overlay/alpha_mach"
DIFFERENCES = "/overlay/differences"
RUNS = "/runs"
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (127, 127, 127),
]


def run_label(bag: Bag) -> str:
    """A run's name: its run folder (runs/<name>/bag), else the bag folder or .mcap stem."""
    path = bag.path
    if path.is_dir() and path.name == "bag" and path.parent.name:
        return path.parent.name
    return bag.name


def entity_name(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", label) or "run"


def unique(labels: list[str]) -> list[str]:
    out, seen = [], {}
    for label in labels:
        count = seen.get(label, 0)
        seen[label] = count + 1
        out.append(label if count == 0 else f"{label}_{count + 1}")
    # a later "x_2" may now collide with an original "x_2": number again until unique
    while len(set(out)) < len(out):
        out = [f"{label}_{i + 1}" for i, label in enumerate(out)]
    return out


class Overlay:
    """Runs read into RunLoggers under /runs/<name>, then sent as one recording (send())."""

    def __init__(self, bags: list[Bag], alpha_limit_deg: float, *, notes: list[str] | None = None):
        self.bags = bags
        self.alpha_limit_deg = alpha_limit_deg
        self.notes = list(notes or [])
        self.labels = unique([run_label(b) for b in bags])
        self.names = unique([entity_name(label) for label in self.labels])
        self.prefixes = [f"{RUNS}/{n}" for n in self.names]
        self.colors = [PALETTE[i % len(PALETTE)] for i in range(len(bags))]
        self.loggers = [
            S.RunLogger(alpha_limit_deg, prefix=p, color=c, name=label, mach_plot=False)
            for p, c, label in zip(self.prefixes, self.colors, self.labels)
        ]
        self.name = "overlay: " + " vs ".join(self.labels)

    def read(self) -> dict:
        """Read every recording; returns topic -> messages read, summed over the runs."""
        from .replay import read_bag

        counts: dict = {}
        for bag, logger in zip(self.bags, self.loggers):
            for topic, n in read_bag(bag, logger).items():
                counts[topic] = counts.get(topic, 0) + n
        return counts

    def recording_id(self) -> str:
        """Derived from the runs' own ids, in order: the same runs give the same file."""
        digest = hashlib.sha256("\n".join(b.recording_id() for b in self.bags).encode())
        return str(uuid.UUID(bytes=digest.digest()[:16]))

    def blueprint(self, *, collapse_panels: bool = False):
        from .replay import run_layout

        return overlay_blueprint(self.prefixes, run_layout(self.loggers), collapse_panels=collapse_panels)

    def send(self, rec) -> None:
        import rerun as rr

        from .machplot import alpha_mach_plot, log_limit, log_outside_model, log_run

        rr.send_recording_name(self.name, recording=rec)
        traces = [logger.trace() for logger in self.loggers]
        for logger in self.loggers:
            logger.log_styles(rec)
        plot = alpha_mach_plot(traces, self.alpha_limit_deg, origin=ALPHA_MACH_ALL)
        plot.log_frame(rec)
        log_limit(rec, plot, self.alpha_limit_deg)
        for order, (name, label, color, trace) in enumerate(
            zip(self.names, self.labels, self.colors, traces)
        ):
            trace.sensed_alpha_deg = None  # one line per run: the true alpha
            log_run(
                rec,
                plot,
                trace,
                plot.path(name),
                color=color,
                envelope=False,
                label_prefix=f"{label}: ",
                run_index=order,
                hatch=False,
                draw_order=float(len(traces) - order),  # the first run on top
            )
        ends = [tr.model_end_mach for tr in traces]
        if all(m is not None for m in ends):
            lasts = [tr.last_mach for tr in traces if tr.last_mach is not None]
            log_outside_model(rec, plot, plot.path("outside_model"), min(ends), min(lasts) if lasts else None)
        rec.log(
            DIFFERENCES, rr.TextDocument(self.differences(traces), media_type="text/markdown"), static=True
        )
        rec.flush(timeout_sec=60.0)  # static first: the file's chunk order never depends on timing
        for logger in self.loggers:
            logger.flush(rec, final=True)

    def differences(self, traces) -> str:
        """The differences panel (module docstring), as markdown: a list per run (lists wrap in
        a narrow panel, tables do not)."""
        rows = [f"## {len(self.labels)} runs overlaid", ""]
        for label, color, logger, tr in zip(self.labels, self.colors, self.loggers, traces):
            rows += [f"**{label}** ({_colour_name(color)})", "", f"- M_alpha=10: {_mach_alpha_10(tr)}"]
            for command, kind in (
                ("SIAD_DEPLOY", "siad_deploy_command"),
                ("PARACHUTE_DEPLOY", "parachute_deploy_command"),
            ):
                c = next((c for c in logger.commands if c["command"] == command), None)
                if c is None:
                    rows.append(f"- {command}: none")
                    continue
                marker = tr.marker(kind)
                mach = f", Mach {marker.mach:.3f}" if marker is not None and marker.mach is not None else ""
                trigger = c["reason"].split(":", 1)[0]
                rows.append(f"- {command}: step {c['step']}, t = {c['time_s']:.2f} s{mach} ({trigger})")
            peak = float(np.max(np.abs(tr.alpha_deg), initial=0.0))
            rows += [f"- peak abs(alpha) up to the parachute: {peak:.2f} deg", ""]
        if len(traces) > 1:
            base_t, base_a = self.loggers[0].alpha_samples()
            for label, logger, tr in zip(self.labels[1:], self.loggers[1:], traces[1:]):
                rows += [f"**{label} against {self.labels[0]}:**", ""]
                rows += [f"- {item}" for item in self._against(traces[0], tr, base_t, base_a, logger)] + [""]
        if self.notes:
            rows += ["**siad-sim compare:**", "", "```", *self.notes, "```"]
        return "\n".join(rows) + "\n"

    def _against(self, base, other, base_t, base_a, logger) -> list[str]:
        out = []
        m_base, m_other = _in_model(base), _in_model(other)  # a crossing after the parachute: none
        if m_base is not None and m_other is not None:
            out.append(f"dM_alpha=10 = {m_other - m_base:+.3f}")
        elif (m_base is None) != (m_other is None):
            out.append(f"M_alpha=10 {_mach_alpha_10(other)} vs {_mach_alpha_10(base)}")
        for kind, title in (("siad_deploy_command", "SIAD"), ("parachute_deploy_command", "parachute")):
            a, b = base.marker(kind), other.marker(kind)
            if a is not None and b is not None:
                out.append(f"{title} command dt = {b.time_s - a.time_s:+.2f} s")
            elif (a is None) != (b is None):
                out.append(f"{title} command only in {'this run' if a is None else 'the first'}")
        t, a = logger.alpha_samples()
        common, ia, ib = np.intersect1d(base_t, t, return_indices=True)
        if common.size:
            d = np.abs(base_a[ia] - a[ib])
            d = d[np.isfinite(d)]
            if d.size:
                out.append(f"max abs(d alpha) = {float(d.max()):.3g} deg over {common.size} common steps")
        return out or ["no difference found"]


def _in_model(trace) -> float | None:
    """M_alpha=10 if the crossing came before the parachute command, else None."""
    return None if trace.mach_alpha_10 is None or trace.limit_after_model_end else trace.mach_alpha_10


def _mach_alpha_10(trace) -> str:
    if trace.mach_alpha_10 is None or not math.isfinite(trace.mach_alpha_10):
        return "never"
    if trace.limit_after_model_end:
        return f"{trace.mach_alpha_10:.3f} (after the parachute)"
    return f"**{trace.mach_alpha_10:.3f}**"


def _colour_name(rgb) -> str:
    names = ["blue", "orange", "green", "red", "purple", "brown", "pink", "olive", "cyan", "grey"]
    return names[PALETTE.index(tuple(rgb))] if tuple(rgb) in PALETTE else str(tuple(rgb))

"""The short human summary auv-sim ends with: what ran, settle times, RMS errors in mm,
peak forces in N, where the bag and the summary JSON are, and the command to run next."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from auv_common.core.metrics import AXES, RMS_AFTER_S, SETTLE_THRESHOLDS

# the settle thresholds as a person reads them: position, then yaw
_THRESHOLD_NAMES = {'0.1': '0.1 m, 0.01 rad', '0.01': '1 cm, 1 mrad'}
_FORCE_UNITS = ('N', 'N', 'N', 'N m')


def compact(value: float | None) -> str:
    """A value in a few significant digits, without an exponent for everyday sizes."""
    if value is None:
        return '-'
    size = abs(value)
    if size >= 1000:
        return f'{value:.0f}'
    if size >= 0.001 or size == 0:
        return f'{value:.3g}'
    return f'{value:.1e}'


def _settle(value: float | None) -> str:
    return 'not settled' if value is None else f'{compact(value)} s'


def _mm(axis: str, value: float | None) -> str:
    if value is None:
        return '-'
    return f'{compact(1000 * value)} {"mrad" if axis == "psi" else "mm"}'


def _table(rows: Sequence[tuple[str, Sequence[str]]], header: Sequence[str]) -> list[str]:
    """Rows of a label and one cell per column, right-aligned under ``header``, with two
    spaces at least between cells so that they never run together."""
    label_w = max(len(label) for label, _ in rows)
    widths = [max(len(h), *(len(cells[i]) for _, cells in rows)) for i, h in enumerate(header)]
    line = ' ' * label_w + ''.join(f'  {h:>{w}}' for h, w in zip(header, widths))
    out = [line.rstrip()]
    for label, cells in rows:
        out.append(f'{label:<{label_w}}' + ''.join(f'  {c:>{w}}' for c, w in zip(cells, widths)))
    return out


def what_ran(config: Mapping[str, Any]) -> str:
    transport = ('offline' if config.get('transport') == 'offline'
                 else f'over DDS ({config.get("clock", "lockstep")})')
    return (f'auv-sim: {config["scenario"]}, law {config["law"]} (Gamma {config["gamma"]}), '
            f'plant {config["plant"]}, {config["duration"]:g} s in steps of '
            f'{config["dt"]:g} s, {transport}')


def summary_lines(summary: Mapping[str, Any], bag: Path | None,
                  summary_file: Path | None, bag_note: str = '') -> list[str]:
    """The lines of the summary of one run (its summary JSON), naming the bag (None:
    ``bag_note`` says why there is none) and the summary file (None: not written)."""
    settle = summary['settle_time_s']
    rows = [(f'settled to {_THRESHOLD_NAMES.get(label, label)}',
             [_settle(settle[label][a]) for a in AXES]) for label in SETTLE_THRESHOLDS]
    rms, peak = summary['rms_error_after_50s'], summary['peak_abs_tau']
    rows.append((f'RMS error after {RMS_AFTER_S:g} s', [_mm(a, rms[a]) for a in AXES]))
    rows.append((f'peak |force| ({summary["tau_frame"]} frame)',
                 [f'{compact(peak[a])} {u}' for a, u in zip(AXES, _FORCE_UNITS)]))
    lines = [what_ran(summary['config']), *_table(rows, AXES)]
    attitude = [a for a in ('roll', 'pitch') if a in rms]
    if attitude:
        lines.append(f'roll, pitch RMS after {RMS_AFTER_S:g} s: '
                     + ', '.join(_mm('psi', rms[a]) for a in attitude))
    run = summary.get('run', {})
    timing = (f' in {run["wall_time_s"]:.1f} s ({run["steps_per_s"]:,.0f} steps/s)'
              if run.get('wall_time_s') and run.get('steps_per_s') else '')
    lines.append(f'{summary["samples"]:,} samples over {summary["duration_s"]:g} s{timing}')
    lines.append(f'bag:      {bag}' if bag is not None else f'bag:      none ({bag_note})')
    lines.append(f'summary:  {summary_file}' if summary_file is not None
                 else 'summary:  not written (--summary FILE.json writes the JSON)')
    if bag is not None:
        lines.append(f'next:     auv-bag analyze {bag} --plots {bag}-plots')
    else:
        lines.append('next:     run with --bag DIR, then auv-bag analyze DIR --plots PLOTS_DIR')
    return lines


__all__ = ['compact', 'summary_lines', 'what_ran']

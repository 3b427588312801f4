"""The run summary as a table for people: units in every header, errors in mm (mrad),
forces in N (N m), columns that never run together, numerical noise shown as 0.

The summary JSON keeps SI units (m, rad, N); only the table scales them.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from auv_common.core.metrics import AXES

# below this (in SI units) a number is the arithmetic's noise, not a measurement
NOISE_FLOOR = 1e-9
ERROR_UNITS = ('mm', 'mm', 'mm', 'mrad')
FORCE_NAMES = ('X', 'Y', 'Z', 'N')
FORCE_UNITS = ('N', 'N', 'N', 'N m')
NOT_SETTLED = 'not settled'


def number(value: float | None, scale: float = 1.0) -> str:
    """``value`` * ``scale`` with four significant digits, without an exponent from 0.001
    to a million; 0 below NOISE_FLOOR, '-' for none."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    if abs(value) < NOISE_FLOOR:
        return '0'
    v = value * scale
    if 1e-3 <= abs(v) < 1e6:
        return f'{v:.{max(0, 3 - math.floor(math.log10(abs(v))))}f}'
    return f'{v:.3e}'


def _grid(rows: Sequence[Sequence[str]], text_last: bool = False) -> list[str]:
    """Rows of cells two spaces apart: the first column left-aligned, numbers right-
    aligned (and a last column of text left-aligned, with ``text_last``)."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    left = {0, len(widths) - 1} if text_last else {0}
    return ['  '.join(c.ljust(w) if i in left else c.rjust(w)
                      for i, (c, w) in enumerate(zip(r, widths))).rstrip() for r in rows]


def _block(title: str, headers: Sequence[str], rows: Sequence[tuple[str, Sequence[str]]]
           ) -> list[list[str]]:
    return [[title, *headers], *([f'  {label}', *cells] for label, cells in rows)]


def summary_table(summary: Mapping[str, Any]) -> str:
    """The numbers of a run summary (``metrics.summarize``, plus ``segments`` if the
    analysis found the controller's states) as aligned lines."""
    settle = summary['settle_time_s']
    err_headers = [f'{a} ({u})' for a, u in zip(AXES, ERROR_UNITS)]
    force_headers = [f'{n} ({u})' for n, u in zip(FORCE_NAMES, FORCE_UNITS)]

    def settled(label: str) -> list[str]:
        return [NOT_SETTLED if settle[label][a] is None else number(settle[label][a])
                for a in AXES]

    def errors(key: str) -> list[str]:
        return [number(summary[key][a], 1e3) for a in AXES]

    def forces(key: str) -> list[str]:
        return [number(summary[key][a]) for a in AXES]

    frame = summary['tau_frame']
    names = list(summary['alpha_hat_final'])
    rows = [
        *_block('settle time (s)', [f'{a}' for a in AXES], [
            ('|error| < 0.1 m, 0.01 rad', settled('0.1')),
            ('|error| < 1 cm, 1 mrad', settled('0.01'))]),
        *_block('tracking error', err_headers, [
            ('RMS after 50 s', errors('rms_error_after_50s')),
            ('max |error| after 50 s', errors('max_abs_error_after_50s')),
            ('final |error|', errors('final_abs_error'))]),
        *_block(f'force of the law ({frame} frame)', force_headers, [
            ('peak |tau|', forces('peak_abs_tau')),
            ('tau at 20 s', forces('tau_at_20s')),
            ('tau final', forces('tau_final'))]),
    ]
    segments = summary.get('segments')
    lines = [f'{summary["samples"]} samples over {summary["duration_s"]:.6g} s'
             + (' of ACTIVE time' if segments else '')
             + ' (settle: the last time above the bound; -: no sample after 50 s)',
             *_grid(rows)]
    if names:
        true = summary['alpha_true']
        lines += _grid([['estimates', *names],
                        ['  final', *(number(summary['alpha_hat_final'][n]) for n in names)],
                        ['  true', *(number(true.get(n)) for n in names)]])
    if segments:
        lines += ['supervisor states (tracking measured over ACTIVE time only)',
                  *_grid([['  state', 'from (s)', 'to (s)', 'reason'],
                          *([f'  {s["state"]}', f'{s["start_s"]:.3f}', f'{s["end_s"]:.3f}',
                             s['reason']] for s in segments)], text_last=True)]
    return '\n'.join(lines)


__all__ = ['NOISE_FLOOR', 'number', 'summary_table']

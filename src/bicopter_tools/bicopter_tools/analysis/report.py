"""Tables of an analysis in the paper's format: Markdown, CSV and JSON.

The paper reports RMSE of roll and pitch in degrees per condition; the Markdown tables here use
the same layout (one row per comparison, one column per axis), with yaw added.
"""

import csv
import io
import json
import math

from .series import AXES

COMPARISONS = {
    'estimate_vs_setpoint': 'estimate vs setpoint (paper\'s measure)',
    'truth_vs_setpoint': 'true attitude vs setpoint',
    'estimate_vs_truth': 'estimate vs true attitude',
}


def _num(v, digits=4):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return '–'
    return f'{v:.{digits}f}'


def _table(header, rows):
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '|'.join('---' for _ in header) + '|']
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


def markdown(result):
    """All tables of :func:`~.metrics.analyze`'s result as Markdown."""
    parts = [f'## {result["bag"]}',
             f'RMSE window t = {result["window_s"][0]:.2f}–{result["window_s"][1]:.2f} s after '
             f'the first estimate (--start, --end): {result["samples"]} estimate samples', '',
             '### RMSE (°)',
             _table(['comparison'] + list(AXES),
                    [[COMPARISONS.get(k, k)] + [_num(v[a]) for a in AXES]
                     for k, v in result['rmse_deg'].items()])]
    if result['steps']:
        parts += ['', '### Step response (true attitude)',
                  _table(['axis', 't (s)', 'step (°)', 'rise 10–90 % (s)', 'overshoot (%)',
                          'settling (s)'],
                         [[s['axis'], _num(s['t_s'], 2),
                           f'{s["from_deg"]:.1f} → {s["to_deg"]:.1f}', _num(s['rise_s'], 3),
                           _num(s['overshoot_pct'], 1), _num(s['settling_s'], 3)]
                          for s in result['steps']])]
    if result['pid_terms']:
        parts += ['', '### PID terms (µs)',
                  _table(['axis', 'P rms', 'I rms', 'D rms', 'P share', 'I share', 'D share'],
                         [[a, _num(v['P'], 1), _num(v['I'], 1), _num(v['D'], 1),
                           f'{v["P_share"]:.0%}', f'{v["I_share"]:.0%}', f'{v["D_share"]:.0%}']
                          for a, v in result['pid_terms'].items()])]
    if result['saturation']:
        parts += ['', '### Actuator saturation',
                  _table(['actuator', 'time at limit (s)', 'share of armed time'],
                         [[n, _num(v['seconds'], 3), f'{v["fraction"]:.1%}']
                          for n, v in sorted(result['saturation'].items())])]
    return '\n'.join(parts) + '\n'


def rows(result):
    """Flat ``(section, item, metric, value)`` rows of every number."""
    out = []
    for comp, values in result['rmse_deg'].items():
        out += [('rmse_deg', comp, a, values[a]) for a in AXES]
    for s in result['steps']:
        item = f'{s["axis"]}@{s["t_s"]:.3f}s'
        out += [('step', item, k, s[k]) for k in ('from_deg', 'to_deg', 'rise_s',
                                                    'overshoot_pct', 'settling_s')]
    for axis, v in result['pid_terms'].items():
        out += [('pid_terms', axis, k, val) for k, val in v.items()]
    for name, v in result['saturation'].items():
        out += [('saturation', name, k, val) for k, val in v.items()]
    return out


def to_csv(result):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(['section', 'item', 'metric', 'value'])
    for r in rows(result):
        w.writerow(['' if v is None else v for v in r])
    return buf.getvalue()


def _clean(obj):
    if isinstance(obj, float) and math.isnan(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def to_json(result):
    return json.dumps(_clean(result), indent=2)

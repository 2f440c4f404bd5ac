"""The page's strip charts keep a bounded history while nothing draws them.

A hidden tab gets no ``requestAnimationFrame`` callbacks but keeps receiving the stream's points;
plot.js runs here in Node.js (the page's own file, no DOM needed to add points) and is fed
10 minutes of 60 Hz points without a single draw.
"""

import json
from pathlib import Path
import shutil
import subprocess

import pytest

PLOT_JS = Path(__file__).resolve().parents[1] / 'web' / 'plot.js'
NODE = shutil.which('node') or shutil.which('nodejs')

FEED = '''
const vm = require('vm');
const fs = require('fs');
const sandbox = {};
vm.createContext(sandbox);
vm.runInContext(fs.readFileSync(process.argv[1], 'utf8') + '\\nthis.StripChart = StripChart;',
                sandbox);
const chart = new sandbox.StripChart({dataset: {}}, {title: 'Roll', unit: 'deg', window: 10,
                                                     series: [{label: 'a'}, {label: 'b'}]});
let most = 0;
for (let k = 0; k < 36000; k++) {          // 600 s at 60 Hz, series b only every 10th point
  chart.add(0, k / 60, Math.sin(k));
  if (k % 10 === 0) chart.add(1, k / 60, 1);
  most = Math.max(most, chart.series[0].t.length);
}
console.log(JSON.stringify({most, a: chart.series[0].t.length, b: chart.series[1].t.length,
                            first: chart.series[0].t[0], points: chart.points}));
'''


@pytest.mark.skipif(NODE is None, reason='Node.js is not installed (apt-get install nodejs)')
def test_points_are_trimmed_on_arrival_not_only_when_drawn():
    out = subprocess.run([NODE, '-e', FEED, str(PLOT_JS)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got['points'] == 36000 + 3600  # every point was taken
    assert got['most'] <= 1.5 * 10 * 60 + 1, got  # never more than 1.5 windows of points
    assert got['first'] >= 600 - 1.5 * 10, got  # and the newest ones are kept
    assert got['b'] <= 1.5 * 10 * 6 + 1, got

"""Screenshot of the ground station under the test bed with wind, for the README.

Runs ``bicopter launch testbed --wind 8 --clock lockstep`` and ``bicopter gui`` on a private
domain, opens the page in headless chromium, lets the plots fill for ``--settle`` seconds and
writes the PNG::

    .venv/bin/python src/bicopter_ground_station/tools/screenshot.py docs/images/ground_station.png
"""

import argparse
from pathlib import Path
import re
import sys
import tempfile
import time

from bicopter_testing.harness import Graph, wait_until

CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                 '--disable-background-networking', '--disable-component-update',
                 '--disable-sync']


def bicopter(*args):
    return [sys.executable, '-m', 'bicopter_cli.main', *args]


def arm_from_page(page, timeout):
    """Press ARM until the mixer reports armed (it refuses while the estimate calibrates)."""
    deadline = time.monotonic() + timeout
    while page.text_content('#armed') != 'ARMED' and time.monotonic() < deadline:
        page.click('#arm')
        page.wait_for_timeout(1000)
        print('arm:', page.text_content('#arm-msg'))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('output', type=Path)
    parser.add_argument('--wind', type=float, default=8.0, help='knots')
    parser.add_argument('--settle', type=float, default=10.0,
                        help='seconds of graph time on the plots before the shot')
    parser.add_argument('--timeout', type=float, default=900.0, help='give up after (s, wall)')
    parser.add_argument('--launch-arg', action='append', default=[],
                        help='more `bicopter launch` arguments, e.g. --launch-arg=--composed')
    parser.add_argument('--no-arm', dest='arm', action='store_false',
                        help="leave arming to the profile (default: press the page's ARM until "
                             'the mixer accepts)')
    parser.add_argument('--clock', choices=('realtime', 'lockstep'), default='lockstep',
                        help='lockstep (default) keeps the loop exact on a loaded machine; the '
                             'plots run on sim time')
    parser.add_argument('--size', default='1500x1000', help='viewport WxH')
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.split('x'))
    graph = Graph(Path(tempfile.mkdtemp(prefix='gs-shot-')))
    try:
        graph.start_command(bicopter('launch', 'testbed', '--wind', str(args.wind), '--clock',
                                     args.clock, '--duration', str(args.settle + 3600),
                                     *args.launch_arg),
                            label='launch')
        gs = graph.start_command(bicopter('gui', '--port', '0', '--foxglove-port', '0'),
                                 label='gui')
        url = wait_until(lambda: re.search(r'http://127\.0\.0\.1:\d+/', gs.output()), 60,
                         what='the ground station address').group(0)
        from playwright.sync_api import sync_playwright
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path='/usr/bin/chromium', args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={'width': width, 'height': height})
            page.goto(url)
            if args.arm:
                arm_from_page(page, args.timeout)
            # settle = seconds of the graph's time on the plots (sim time in lockstep, which may
            # run slower than the wall clock on a loaded machine)
            page.wait_for_function(
                "s => Number(document.getElementById('chart-roll').dataset.span || 0) >= s",
                arg=args.settle, timeout=args.timeout * 1000, polling=500)
            args.output.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.output))
            browser.close()
        print(f'wrote {args.output}')
    finally:
        graph.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())

#!/bin/bash
# The monitor page in a real browser: cdhd-master --device sim --enable, cdhd-echo and
# cdhd-monitor over loopback DDS (a unique device name, a free port); headless Chromium opens
# the page, driven over the DevTools protocol on a pipe (Python stdlib only). Checked from
# the page's own state (the data attributes of #monitor-status):
#   - live data: frames arrive, the pose and the tensions change, the 3D points are valid;
#   - a command without the token is refused (HTTP 403, also from the page's buttons), one
#     with the token goes through (pause -> PAUSED -> resume -> ENABLED);
#   - a cdhd-robot-sim's NodeStatus renders as a row of the nodes table (WAITING);
#   - the echo killed with SIGKILL shows as fading_out / lost;
#   - the monitor killed: the page says the stream is lost; restarted: it reconnects.
# Screenshots are kept in ARTEFACT_DIR (monitor.png, monitor_lost.png).
#
#   check_monitor_browser.sh BUILD_DIR [ARTEFACT_DIR]
#
# Environment: CDHD_MONITOR_DOMAIN (79), CDHD_MONITOR_TIMEOUT_S (per wait, 40; the page's
# first load waits twice that: Chromium compiling three.js on a loaded 2-core VM is slow).
# Exits 77 (skipped) when chromium is not installed.
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$(cd "$1" && pwd)
ART=${2:-$BUILD/test_artefacts/monitor}
command -v chromium >/dev/null 2>&1 || { echo "SKIP: chromium not installed"; exit 77; }
mkdir -p "$ART"
exec python3 - "$BUILD" "$ART" <<'PY'
import base64, fcntl, json, os, select, shutil, signal, socket, subprocess, sys, tempfile, time
import urllib.error, urllib.request

BUILD, ART = sys.argv[1], sys.argv[2]
DOMAIN = os.environ.get('CDHD_MONITOR_DOMAIN', '79')
TIMEOUT = float(os.environ.get('CDHD_MONITOR_TIMEOUT_S', '40'))
PROFILE = 'cdhd.participant.loopback.udp'  # UDP only: a SIGKILL leaves no SHM behind
DEVICE = f'mon{os.getpid()}'
ROBOT = f'rob{os.getpid()}'  # a node of the nodes table (no servo_cp: it waits)
TOKEN = 'browser-test-token'
WORK = tempfile.mkdtemp(prefix='cdhd_monitor_browser_')
T0 = time.time()
procs = {}


def log(msg):
    print(f'[{time.time() - T0:5.1f} s] {msg}', flush=True)


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


PORT = free_port()
BASE = f'http://127.0.0.1:{PORT}'


def start(name, args):
    out = open(os.path.join(WORK, name + '.log'), 'w')
    procs[name] = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL)


def start_monitor():
    start('monitor', [f'{BUILD}/remote/cdhd-monitor', '--profile', PROFILE, '--domain', DOMAIN,
                      '--device', DEVICE, '--port', str(PORT), '--token', TOKEN,
                      '--workspace', '6', '--node', ROBOT, '--duration', '120'])


def stop(name, sig=signal.SIGTERM):
    p = procs.get(name)
    if p and p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def fail(msg):
    print(f'FAIL: {msg}', flush=True)
    for name in procs:
        path = os.path.join(WORK, name + '.log')
        print(f'--- {name} log (tail)')
        with open(path) as f:
            print(''.join(f.readlines()[-25:]))
    raise SystemExit(1)


def eventually(what, fn, timeout=TIMEOUT, every=0.2):
    end = time.time() + timeout
    last = None
    while time.time() < end:
        try:
            last = fn()
            if last:
                return last
        except Exception as e:  # not up yet
            last = e
        time.sleep(every)
    fail(f'{what} within {timeout} s (last: {last!r})')


def http(method, path, body=None, headers=None):
    req = urllib.request.Request(BASE + path, method=method, headers=headers or {},
                                 data=None if body is None else json.dumps(body).encode())
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read() or b'{}')
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b'{}')


class Browser:
    """Headless Chromium over the DevTools protocol on a pipe (--remote-debugging-pipe:
    commands on fd 3, replies on fd 4, NUL-terminated JSON)."""

    def __init__(self, url, width=1400, height=1150):
        def high(fd):
            h = fcntl.fcntl(fd, fcntl.F_DUPFD, 20)
            os.close(fd)
            return h
        to_r, self.to_w = map(high, os.pipe())
        self.from_r, from_w = map(high, os.pipe())
        self.profile = tempfile.mkdtemp(prefix='chromium_', dir=WORK)
        args = ['chromium', '--headless=new', '--no-sandbox', '--remote-debugging-pipe',
                '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-first-run',
                '--no-default-browser-check', '--disable-extensions', '--mute-audio',
                '--disable-background-networking', '--disable-component-update',
                '--disable-background-timer-throttling', '--disable-renderer-backgrounding',
                f'--user-data-dir={self.profile}', f'--window-size={width},{height}', url]
        self.proc = subprocess.Popen(
            ['bash', '-c', f'exec 3<&{to_r} 4>&{from_w} {to_r}<&- {from_w}>&-; exec "$@"',
             'cdp', *args], pass_fds=(to_r, from_w), stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=open(os.path.join(WORK, 'chromium.log'), 'w'))
        os.close(to_r)
        os.close(from_w)
        self.buf = b''
        self.next_id = 0
        self.session = None

    def _read(self, timeout):
        end = time.time() + timeout
        while b'\0' not in self.buf:
            left = end - time.time()
            if left <= 0:
                raise TimeoutError('no reply from chromium')
            r, _, _ = select.select([self.from_r], [], [], left)
            if r:
                chunk = os.read(self.from_r, 1 << 20)
                if not chunk:
                    raise EOFError('chromium closed the pipe')
                self.buf += chunk
        msg, self.buf = self.buf.split(b'\0', 1)
        return json.loads(msg)

    def call(self, method, params=None, session=True, timeout=30):
        self.next_id += 1
        m = {'id': self.next_id, 'method': method, 'params': params or {}}
        if session and self.session:
            m['sessionId'] = self.session
        os.write(self.to_w, json.dumps(m).encode() + b'\0')
        while True:
            r = self._read(timeout)
            if r.get('id') == self.next_id:
                if 'error' in r:
                    raise RuntimeError(f'{method}: {r["error"]}')
                return r.get('result', {})

    def attach(self):
        def page():
            for t in self.call('Target.getTargets', session=False)['targetInfos']:
                if t['type'] == 'page':
                    return t['targetId']
        target = eventually('a page target in chromium', page)
        self.session = self.call('Target.attachToTarget', {'targetId': target, 'flatten': True},
                                 session=False)['sessionId']

    def eval(self, expr):
        r = self.call('Runtime.evaluate', {'expression': expr, 'returnByValue': True})
        return r.get('result', {}).get('value')

    def status(self):
        v = self.eval("(() => { const e = document.getElementById('monitor-status');"
                      " return e ? JSON.stringify(Object.assign({}, e.dataset)) : '{}'; })()")
        return json.loads(v or '{}')

    def screenshot(self, path):
        m = self.call('Page.getLayoutMetrics')['cssContentSize']
        clip = {'x': 0, 'y': 0, 'width': m['width'], 'height': m['height'], 'scale': 1}
        data = self.call('Page.captureScreenshot', {'format': 'png', 'clip': clip,
                                                     'captureBeyondViewport': True},
                         timeout=60)['data']
        with open(path, 'wb') as f:
            f.write(base64.b64decode(data))

    def close(self):
        try:
            self.call('Browser.close', session=False, timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def num(s, key, default=0.0):
    try:
        return float(s.get(key, default))
    except ValueError:
        return default


browser = None
try:
    start('master', [f'{BUILD}/master/cdhd-master', '--device', 'sim', '--enable',
                     '--duration', '120', '--profile', PROFILE, '--domain', DOMAIN,
                     '--device-name', DEVICE, '--stream-qos', 'light'])
    start('echo', [f'{BUILD}/remote/cdhd-echo', '--profile', PROFILE, '--domain', DOMAIN,
                   '--device-name', DEVICE, '--stiffness', '50', '--max-force', '5', '--stream-qos', 'light'])
    start('robot', [f'{BUILD}/remote/cdhd-robot-sim', '--profile', PROFILE, '--domain', DOMAIN,
                    '--robot', ROBOT, '--stream-qos', 'light', '--duration', '120'])
    start_monitor()

    def live():
        code, f = http('GET', '/api/state')
        src = {s['source_id']: s for s in f.get('status', {}).get('sources', [])}
        return (f.get('pose', {}).get('fresh') and f.get('status', {}).get('fresh') and
                src.get(1, {}).get('mode') == 'active' and
                f.get('operating_state', {}).get('state') == 'ENABLED')
    eventually('live pose, status and an active echo source at /api/state', live)
    log('system live: pose, status, echo source active, ENABLED')

    # Commands without the token are refused, before any browser is involved.
    code, body = http('POST', '/api/command', {'command': 'disable'})
    if code != 403:
        fail(f'a command without the token got {code} {body}')
    code, body = http('POST', '/api/command', {'command': 'disable', 'token': TOKEN + 'x'})
    if code != 403:
        fail(f'a command with a wrong token got {code} {body}')
    log('commands without / with a wrong token: 403')

    browser = Browser(f'{BASE}/?workspace=1#token={TOKEN}')
    browser.attach()
    log('browser attached')
    s = eventually('the page connected and receiving frames',
                   lambda: (lambda s: s if s.get('connected') == '1' and num(s, 'frames') > 10
                            and s.get('hello') == '1' else None)(browser.status()),
                   timeout=2 * TIMEOUT)
    a = s
    time.sleep(1.5)
    b = browser.status()
    log(f"page: {b.get('frames')} frames, webgl {b.get('webgl')}, state {b.get('state')}, "
        f"redraw ms: scene {b.get('costScene')}, chart {b.get('costChart')}, panels {b.get('costPanels')}")
    if not num(b, 'poseSeq') > num(a, 'poseSeq'):
        fail(f"pose seq did not advance on the page: {a.get('poseSeq')} -> {b.get('poseSeq')}")
    if not num(b, 'poseChanges') > num(a, 'poseChanges'):
        fail('the pose on the page did not change')
    if not num(b, 'tensionChanges') > num(a, 'tensionChanges'):
        fail('the tensions on the page did not change')
    if b.get('pointsOk') != '1':
        fail('the page has no valid device points')
    if b.get('source1Mode') != 'active':
        fail(f"source 1 not active on the page: {b.get('source1Mode')}")
    # The robot's NodeStatus (msg_json keys) as a row of the nodes table: the page sets the
    # node's data attributes after rendering the table, so a key it cannot read fails here.
    eventually(f'the node {ROBOT} WAITING on the page',
               lambda: browser.status().get(f'node{ROBOT}State') == 'WAITING')
    row = browser.eval("document.getElementById('nodes').tBodies[0].textContent") or ''
    if ROBOT not in row or 'WAITING' not in row:
        fail(f'the nodes table does not show {ROBOT} WAITING: {row!r}')
    log(f'node {ROBOT}: WAITING in the nodes table, flags {browser.status().get(f"node{ROBOT}Flags")!r}')
    eventually('the workspace surface loaded',
               lambda: browser.status().get('workspace') in ('ready', 'shown'))
    time.sleep(1.0)
    shot = os.path.join(ART, 'monitor.png')
    browser.screenshot(shot)
    log(f'screenshot {shot}')

    # The page's buttons: with the token (from the URL fragment) pause and resume go through.
    browser.eval("document.querySelector('button[data-cmd=pause]').click()")
    eventually('PAUSED on the page after the pause button',
               lambda: browser.status().get('state') == 'PAUSED')
    browser.eval("document.querySelector('button[data-cmd=resume]').click()")
    eventually('ENABLED on the page after the resume button',
               lambda: browser.status().get('state') == 'ENABLED')
    # Without the token the page's button is refused (403) and the state stays.
    browser.eval("document.getElementById('token').value = '';"
                 "document.querySelector('button[data-cmd=disable]').click()")
    eventually('the page reporting the refused command',
               lambda: (browser.eval("document.getElementById('cmd-result').textContent") or '')
               .startswith('disable: 403'))
    time.sleep(0.5)
    if browser.status().get('state') != 'ENABLED':
        fail('a command without the token changed the state')
    log('buttons: pause/resume with the token went through, disable without it refused (403)')

    # A source killed mid-run fades out and is lost.
    procs['echo'].kill()
    procs['echo'].wait()
    t_kill = time.time()
    eventually('source 1 fading_out or lost on the page',
               lambda: browser.status().get('source1Mode') in ('fading_out', 'lost'))
    log(f'echo killed: page shows {browser.status().get("source1Mode")} '
        f'after {time.time() - t_kill:.2f} s')
    eventually('source 1 lost on the page', lambda: browser.status().get('source1Mode') == 'lost')
    log('source 1 lost')

    # The monitor killed: the page says so; restarted on the same port: it reconnects.
    frames_before = num(browser.status(), 'frames')
    stop('monitor', signal.SIGKILL)
    eventually('the page saying the stream is lost',
               lambda: browser.status().get('connected') == '0' and
               browser.eval("!document.getElementById('lost-banner').hidden"))
    browser.screenshot(os.path.join(ART, 'monitor_lost.png'))
    log('monitor killed: page shows the lost-stream banner')
    start_monitor()
    eventually('the page reconnected with new frames',
               lambda: (lambda s: s.get('connected') == '1' and num(s, 'reconnects') > 0 and
                        num(s, 'frames') > frames_before + 5)(browser.status()))
    log('monitor restarted: page reconnected')
    print(f'ok ({time.time() - T0:.1f} s)')
finally:
    if browser:
        browser.close()
    for name in ('echo', 'robot', 'monitor', 'master'):
        stop(name)
    shutil.rmtree(WORK, ignore_errors=True)
PY

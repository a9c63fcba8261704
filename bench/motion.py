#!/usr/bin/env python3
"""bench/motion.py BUILD_DIR [--seconds S] [--warmup W]: motion quality (issue 18, bench/run's
measure 10). One object turns about z at 90 degrees a second; a sender sends its samples over
loopback with the timing of a real link, and a 60 Hz subscriber (the daemon's frames) measures
how smoothly and how late each renderer shows the motion. Python 3 standard library only; the
daemon is BUILD_DIR/daemon/orientd, one at a time.

Inputs (deterministic: random.Random with a fixed seed per input, so every renderer of an input
gets the same samples at the same times):
  A  30 Hz, each sample taken at s_k = k/30 + U(-8 ms, +8 ms), sent at s_k + U(0, 20 ms)
  B  200 Hz LAN: s_k = k/200, sent at s_k
  C  reordering: s_k = k/60, sent at s_k + U(0, 60 ms)
Sample k carries the orientation of angle 90 deg/s x s_k, "t": s_k (the sender's clock:
time.monotonic() minus the run's start) and "seq": k. Sends are scheduled in send-time order
(a heap), so a datagram may overtake earlier ones.

Renderers, each in its own daemon (--tick-hz 60 --log-level warn and its flags): snap, follow
(tau 100 ms), interp at a fixed 100 ms with and without "t", interp --interp-delay-ms auto with
and without "t"; input C runs interp at 100 ms with "t" only. And the naive renderer, computed
here at every frame of the same run: the angle of the newest datagram sent by then (by the
bench's own send times; loopback delivers in tens of microseconds), what a client that draws
the newest datagram it got would show. It is each row's reference.

Metrics over the frames whose time is past the warm-up:
  lag      the frame's time on the sender's clock minus (its angle / 90 deg/s), in ms. The frame's
           "t" (daemon clock) is mapped onto the sender's clock with the offset of the ping
           (pong "t" against the midpoint of its round trip) with the smallest round trip, of
           8 before and 8 after the run; min over frames of (arrival - frame t) is kept in the
           raw figures as a cross-check (offset_frames_minus_ping_ms: it is later than the
           ping's by the tick's own work and the delivery, a fraction of a millisecond).
  vel sd   the standard deviation of consecutive frames' angle differences over their daemon
           "t" differences, deg/s (a perfect renderer: 0 around a mean of 90).
  still    the share of consecutive tick pairs in which the angle did not change: a delta frame
           that does not list the object (it did not change), and every skipped tick number
           (frames are sent every tick, empty ones too), counts as still.
Angles are unwrapped (each frame's angle is taken within half a turn of the one before, the
first within half a turn of the true angle).

Input C also reports the daemon's stats deltas over the whole run (stale, interp_dropped,
late_samples, t_refused): no sample may be refused.
"""
import argparse
import bisect
import heapq
import json
import math
import os
import random
import select
import socket
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'tests', 'integration'))
import harness  # noqa: E402

SPEED_DEG = 90.0                 # deg/s
SPEED = math.radians(SPEED_DEG)  # rad/s
TICK_HZ = 60
NAME = 'motion'
LEAD = 0.05      # s between the run's start (sender time 0) and now, so sample 0 is in the future
TAIL = 0.15      # s the loop runs past the last measured frame's time
RENEW_S = 3.0    # subscription renewal period (it lasts 10 s)
PINGS = 8
STILL_RAD = 1e-9


class Input:
    def __init__(self, key, label, hz, jitter, delay, seed):
        self.key, self.label, self.hz = key, label, hz
        self.jitter, self.delay, self.seed = jitter, delay, seed

    def schedule(self, total):
        """[(send time, k, sample time)] as a heap, sender clock, samples up to total + LEAD."""
        rng = random.Random(self.seed)
        out, k = [], 0
        while k / self.hz <= total + LEAD:
            s = k / self.hz + (rng.uniform(-self.jitter, self.jitter) if self.jitter else 0.0)
            d = rng.uniform(0.0, self.delay) if self.delay else 0.0
            out.append((s + d, k, s))
            k += 1
        heapq.heapify(out)
        return out


INPUTS = {
    'A': Input('A', '30 Hz ± 8 ms, 0–20 ms delay', 30, 0.008, 0.020, 1801),
    'B': Input('B', '200 Hz LAN', 200, 0.0, 0.0, 1802),
    'C': Input('C', 'reordering: 60 Hz, 0–60 ms delay', 60, 0.0, 0.060, 1803),
}


class Renderer:
    def __init__(self, key, label, mode, flags, with_t):
        self.key, self.label, self.mode = key, label, mode
        self.flags, self.with_t = flags, with_t


INTERP100 = ['--mode', 'interp', '--interp-delay-ms', 100]
AUTO = ['--mode', 'interp', '--interp-delay-ms', 'auto']
RENDERERS = {
    'snap': Renderer('snap', 'snap', 'snap', ['--mode', 'snap'], True),
    'follow': Renderer('follow', 'follow (100 ms)', 'follow',
                       ['--mode', 'follow', '--smoothing-ms', 100], True),
    'interp': Renderer('interp', 'interp 100 ms, with t', 'interp', INTERP100, True),
    'interp-no-t': Renderer('interp-no-t', 'interp 100 ms, without t', 'interp', INTERP100, False),
    'auto': Renderer('auto', 'interp auto, with t', 'interp', AUTO, True),
    'auto-no-t': Renderer('auto-no-t', 'interp auto, without t', 'interp', AUTO, False),
}

ALL = ['snap', 'follow', 'interp', 'interp-no-t', 'auto', 'auto-no-t']
CASES = [('A', r) for r in ALL] + [('B', r) for r in ALL] + [('C', 'interp')]
# bench/run --smoke: one case per kind of renderer that has a target or is new, ~1.3 s each.
SMOKE_CASES = [('A', 'snap'), ('A', 'auto'), ('B', 'auto'), ('C', 'interp')]

# (input, renderer) -> (target text, check(metrics, stats deltas) -> bool)
TARGETS = {
    ('A', 'auto'): ('lag p50 ≤ 75 ms, vel sd ≤ 3 °/s, 0 still frames',
                    lambda m, s: m['lag_p50'] <= 75 and m['vel_sd'] <= 3 and m['still'] == 0),
    ('B', 'auto'): ('lag p50 ≤ 25 ms, vel sd ≤ 3 °/s, 0 still frames',
                    lambda m, s: m['lag_p50'] <= 25 and m['vel_sd'] <= 3 and m['still'] == 0),
    ('C', 'interp'): ('no sample refused (stale + interp_dropped = 0), vel sd ≤ 3 °/s',
                      lambda m, s: s['stale'] + s['interp_dropped'] == 0 and m['vel_sd'] <= 3),
}


class Table:
    """bench/run's table, for running this file alone."""

    def __init__(self):
        self.rows = []

    def add(self, measure, case, value, reference, ratio, target, met):
        verdict = 'met' if met is True else ('**MISSED**' if met is False else '-')
        self.rows.append((measure, case, value, reference, ratio, target, verdict))

    def markdown(self):
        head = ('Measure', 'Case', 'orientd', 'Reference (same run)', 'Ratio', 'Target', 'Met')
        out = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
        for r in self.rows:
            out.append('| ' + ' | '.join(str(c) for c in r) + ' |')
        return '\n'.join(out)


class CaseFailed(Exception):
    pass


# ---- statistics ----------------------------------------------------------------------------


def quantile(xs, q):
    """Linear interpolation between the order statistics (numpy's default)."""
    if not xs:
        return float('nan')
    s = sorted(xs)
    pos = (len(s) - 1) * q
    i = int(math.floor(pos))
    j = min(i + 1, len(s) - 1)
    return s[i] + (s[j] - s[i]) * (pos - i)


def sd(xs):
    return statistics.pstdev(xs) if len(xs) > 1 else float('nan')


def unwrap(theta, ref):
    """theta plus the whole turns that bring it within half a turn of ref."""
    return theta + 2 * math.pi * round((ref - theta) / (2 * math.pi))


def metrics(samples):
    """samples: [(tick, frame t (daemon s), frame time on the sender clock (s), angle (rad))],
    in tick order. Lag, velocity and still frames as the module docstring says."""
    lags = [(s - a / SPEED) * 1000.0 for _, _, s, a in samples]
    vel, pairs, still = [], 0, 0
    for (k0, t0, _, a0), (k1, t1, _, a1) in zip(samples, samples[1:]):
        gap = k1 - k0
        pairs += gap
        still += gap - 1 + (1 if abs(a1 - a0) < STILL_RAD else 0)
        vel.append(math.degrees(a1 - a0) / (t1 - t0))
    return {'frames': len(samples), 'lag_p50': quantile(lags, 0.5),
            'lag_p5': quantile(lags, 0.05), 'lag_p95': quantile(lags, 0.95),
            'lag_sd': sd(lags), 'vel_mean': statistics.fmean(vel) if vel else float('nan'),
            'vel_sd': sd(vel), 'pairs': pairs, 'still': still,
            'still_pct': 100.0 * still / pairs if pairs else float('nan')}


def analyse(frames, sent, daemon_minus_local, t_start, warmup, total):
    """frames: [(arrival (local s), tick, t, q or None)]; sent: [(send time, k, sample time)]
    on the sender clock, in send order. Returns (daemon renderer's metrics, naive's)."""
    by_tick = {}
    for f in frames:
        by_tick.setdefault(f[1], f)
    shown, naive = [], []
    cur = None
    send_times = [x[0] for x in sent]
    for tick in sorted(by_tick):
        _, _, t, q = by_tick[tick]
        s = t - daemon_minus_local - t_start
        if q is not None:
            a = 2.0 * math.atan2(q[3], q[0])
            cur = unwrap(a, cur if cur is not None else SPEED * s)
        if cur is None or not warmup <= s <= total:
            continue
        shown.append((tick, t, s, cur))
        i = bisect.bisect_right(send_times, s) - 1
        if i >= 0:
            naive.append((tick, t, s, SPEED * sent[i][2]))
    # naive is computed at the frames received: a lost frame is not the naive client's still
    m, n = metrics(shown), metrics(naive)
    n['pairs'] -= sum(k1 - k0 - 1 for (k0, *_), (k1, *_) in zip(naive, naive[1:]))
    n['still'] -= sum(k1 - k0 - 1 for (k0, *_), (k1, *_) in zip(naive, naive[1:]))
    n['still_pct'] = 100.0 * n['still'] / n['pairs'] if n['pairs'] else float('nan')
    return m, n


# ---- one daemon run ------------------------------------------------------------------------


def clock_offset(ctl, best=None):
    """(rtt, daemon clock - local clock) of the ping with the smallest round trip."""
    for i in range(PINGS):
        t0 = time.monotonic()
        r = ctl.request(harness.pad({'op': 'ping', 'id': 'ping-%d' % i}), timeout=1.0)
        t1 = time.monotonic()
        if not r or r.get('op') != 'pong':
            continue
        cand = (t1 - t0, r['t'] - (t0 + t1) / 2)
        if best is None or cand[0] < best[0]:
            best = cand
    return best


def stat_deltas(st0, st1):
    keys = ('stale', 'interp_dropped', 'late_samples', 't_refused', 'seq_resyncs')
    out = {k: st1.get(k, 0) - st0.get(k, 0) for k in keys}
    u0, u1 = st0.get('updates', {}), st1.get('updates', {})
    out['applied'] = u1.get('set', 0) - u0.get('set', 0)
    out['rejected'] = {k: v - st0.get('rejected', {}).get(k, 0)
                       for k, v in st1.get('rejected', {}).items()
                       if v - st0.get('rejected', {}).get(k, 0)}
    return out


def start_reason(err):
    """The daemon's own words from harness.Daemon's AssertionError."""
    text = str(err)
    if 'stderr:' in text:
        text = text.split('stderr:', 1)[1]
    lines = [l.strip() for l in text.strip().splitlines() if l.strip()]
    return lines[0][:200] if lines else text[:200]


def drive(d, inp, rend, warmup, seconds):
    """Runs the input against the started daemon d; returns the case's figures."""
    total = warmup + seconds
    ctl, sub = d.client(), d.client()
    snd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        snd.bind(('127.0.0.1', 0))
        snd.setblocking(False)
        sub.sock.setblocking(False)
        best = clock_offset(ctl)
        st0 = ctl.stats()
        cookie = sub.cookie()
        submsg = {'op': 'subscribe', 'filter': [NAME], 'hz': TICK_HZ}
        r = sub.request(harness.pad(dict(submsg, id='sub', cookie=cookie)), timeout=2.0)
        if not r or r.get('op') != 'subscribed':
            raise CaseFailed('subscribe: %r' % (r,))
        if r.get('every') != 1:
            raise CaseFailed('subscribed with every=%r, not every tick' % r.get('every'))
        sub._stash.clear()  # frames from before the run: the object does not exist yet
        heap = inp.schedule(total)
        sent, frames, replies = [], [], {}
        asm = harness.FrameAssembler()
        renewals = 0
        t_start = time.monotonic() + LEAD
        end = t_start + total + TAIL
        next_renew = time.monotonic() + RENEW_S

        def send_sub(with_cookie=True):
            m = dict(submsg, id='renew')
            if with_cookie and cookie:
                m['cookie'] = cookie
            sub.send(harness.pad(m))

        while True:
            now = time.monotonic()
            while heap and t_start + heap[0][0] <= now:
                _, k, s = heapq.heappop(heap)
                msg = {'op': 'set', 'name': NAME, 'q': harness.axis_angle([0, 0, 1], SPEED * s),
                       'seq': k, 'mode': rend.mode}
                if rend.with_t:
                    msg['t'] = round(s, 9)
                data = json.dumps(msg, separators=(',', ':')).encode()
                now = time.monotonic()
                snd.sendto(data, d.addr)
                sent.append((now - t_start, k, s))
            if now >= end:
                break
            if now >= next_renew:
                send_sub()
                next_renew += RENEW_S
            wake = min(end, next_renew, t_start + heap[0][0] if heap else end)
            ready, _, _ = select.select([sub.sock, snd], [], [], max(0.0, wake - now))
            for sock in ready:
                while True:
                    try:
                        raw = sock.recv(65536)
                    except (BlockingIOError, InterruptedError):
                        break
                    except ConnectionRefusedError:
                        continue
                    arrival = time.monotonic()
                    try:
                        m = json.loads(raw)
                    except ValueError:
                        continue
                    op = m.get('op')
                    if sock is snd:  # sets carry no ack: only errors come back
                        key = m.get('code', op)
                        replies[key] = replies.get(key, 0) + 1
                    elif op == 'state':
                        f = asm.add(m, raw)
                        if f is not None:
                            frames.append((arrival, f.tick, f.t, f.objects.get(NAME)))
                    elif op == 'challenge':
                        cookie = m.get('cookie')
                        send_sub()
                    elif op == 'error' and m.get('code') == 'bad_cookie':
                        cookie = None
                        send_sub(False)
                    elif op == 'subscribed':
                        renewals += 1
        best = clock_offset(ctl, best)
        st1 = ctl.stats()
        if not d.alive():
            raise CaseFailed('orientd died during the run')
    finally:
        snd.close()
        ctl.close()
        sub.close()
    if best is None:
        raise CaseFailed('no pong from orientd')
    daemon_minus_local = best[1]
    # local - daemon seen by the frames: min over frames of (arrival - frame t), later than
    # the ping's by the tick's own work and delivery
    frame_off = min((f[0] - f[2] for f in frames), default=float('nan'))
    m, n = analyse(frames, sent, daemon_minus_local, t_start, warmup, total)
    if m['frames'] < 2:
        raise CaseFailed('%d frames showed the object after the warm-up (%d frames in all)'
                         % (m['frames'], len(frames)))
    return {'input': inp.key, 'renderer': rend.key, 'warmup': warmup, 'seconds': seconds,
            'frames': len(frames), 'shown': m['frames'], 'sent': len(sent), 'metrics': m,
            'naive': n, 'stats': stat_deltas(st0, st1), 'replies': replies,
            'renewals': renewals, 'ping_rtt_ms': best[0] * 1000.0,
            'offset_frames_minus_ping_ms': (frame_off + daemon_minus_local) * 1000.0
            if frame_off == frame_off else float('nan'),
            'flags': [str(f) for f in rend.flags]}


def run_case(inp, rend, warmup, seconds):
    """One daemon run. A daemon that does not start (a flag it does not know yet) or a run that
    goes wrong is a case with 'failed' (and 'stage'), not an exception."""
    flags = ['--tick-hz', TICK_HZ, '--log-level', 'warn'] + rend.flags
    base = {'input': inp.key, 'renderer': rend.key, 'flags': [str(f) for f in rend.flags]}
    try:
        d = harness.Daemon(*flags)
    except (AssertionError, OSError) as e:
        return dict(base, failed='orientd did not start: ' + start_reason(e), stage='start')
    try:
        with d:
            return drive(d, inp, rend, warmup, seconds)
    except (CaseFailed, AssertionError, OSError, KeyError, ValueError, TypeError) as e:
        msg = str(e).strip().splitlines()
        return dict(base, failed='%s: %s' % (type(e).__name__, (msg[0] if msg else '')[:200]),
                    stage='run')


# ---- the table -----------------------------------------------------------------------------


def fmt(x, digits=1):
    return 'n/a' if x != x else '%.*f' % (digits, x)


def describe(m):
    return ('lag p50 %s ms (p5–p95 %s–%s), sd %s, vel sd %s °/s, still %s%%'
            % (fmt(m['lag_p50']), fmt(m['lag_p5']), fmt(m['lag_p95']), fmt(m['lag_sd']),
               fmt(m['vel_sd']), fmt(m['still_pct'])))


def add_row(table, case, seconds):
    inp, rend = INPUTS[case['input']], RENDERERS[case['renderer']]
    label = '%s %s, %g s: %s' % (inp.key, inp.label, seconds, rend.label)
    target, check = TARGETS.get((inp.key, rend.key), ('-', None))
    measure = '10 Motion'
    if case.get('failed'):
        table.add(measure, label, '**failed**: ' + case['failed'], '-', '-', target, False)
        return
    m, n, st = case['metrics'], case['naive'], case['stats']
    value = describe(m)
    if inp.key == 'C':
        value = ('refused: stale %d + interp_dropped %d; late_samples %d, seq_resyncs %d, '
                 't_refused %d; %s' % (st['stale'], st['interp_dropped'], st['late_samples'],
                                       st['seq_resyncs'], st['t_refused'], value))
    ref = ('naive (newest datagram): lag p50 %s ms (p5–p95 %s–%s), vel sd %s °/s, still %s%%'
           % (fmt(n['lag_p50']), fmt(n['lag_p5']), fmt(n['lag_p95']), fmt(n['vel_sd'], 0),
              fmt(n['still_pct'], 0)))
    ratio = ('%.2f × naive lag' % (m['lag_p50'] / n['lag_p50'])
             if n['lag_p50'] == n['lag_p50'] and n['lag_p50'] > 0 else '-')
    table.add(measure, label, value, ref, ratio, target, check(m, st) if check else None)


def measure(orientd, table, seconds=6.0, warmup=3.0, cases=None, log=sys.stderr):
    """Runs the cases ((input, renderer) keys; all of CASES by default), one daemon at a time,
    adds one row per case to table (bench/run's Table or this file's), returns the cases'
    figures (dicts; a failed case has 'failed' and 'stage': 'start' or 'run')."""
    harness.ORIENTD = orientd
    out = []
    for ik, rk in cases or CASES:
        t0 = time.monotonic()
        c = run_case(INPUTS[ik], RENDERERS[rk], warmup, seconds)
        c['wall_s'] = time.monotonic() - t0
        out.append(c)
        add_row(table, c, seconds)
        if log:
            print('bench/motion: %s %s: %s (%.1f s)'
                  % (ik, rk, c.get('failed') or describe(c['metrics']), c['wall_s']), file=log)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('build', help='a build with daemon/orientd')
    ap.add_argument('--seconds', type=float, default=6.0, help='measured seconds per case')
    ap.add_argument('--warmup', type=float, default=3.0, help='seconds before measuring')
    ap.add_argument('--raw', help='write every case\'s figures as JSON to this file')
    args = ap.parse_args()
    orientd = os.path.join(os.path.abspath(args.build), 'daemon', 'orientd')
    if not os.access(orientd, os.X_OK):
        sys.exit('bench/motion.py: %s is missing; build %s first' % (orientd, args.build))
    table = Table()
    cases = measure(orientd, table, args.seconds, args.warmup)
    print(table.markdown())
    if args.raw:
        with open(args.raw, 'w') as f:
            json.dump(cases, f, indent=1, default=str)
    return 0


if __name__ == '__main__':
    sys.exit(main())

# SPDX-License-Identifier: MIT
"""Tracking the pen and classifying swipes (paper section 2.2, Figure 4).

Per the paper, the gesture input is generated from the device state of the
current frame and of the frame before: each lit blob is followed by a track
whose velocity is (p_k - p_{k-1}) / (t_k - t_{k-1}). Several blobs are tracked
at once (the pen, a lamp, a blinking LED...): a blob joins the track whose
predicted position p + v dt is nearest, within a gate of
gate_base + gate_speed |v| dt (+ gate_young for a track seen fewer than 3
times) frame widths; the pen is the track that moves like a swipe, lamps never
do. A blob far from every prediction starts a new track, so a pen switched
off and on somewhere else never makes a jump that looks like a swipe. A new
track that moves, and whose motion run back over the gap leads to where a
track was last seen within max_gap, continues that track's stroke (a pen
that set off while hidden by the hand or merged with a lamp); a still blob
(a blinking LED, the next lamp) continues nothing.

A swipe (right: +x in the image, left: -x) is emitted as soon as a track's
last max_duration seconds contain a stretch that is
  * long enough:     |dx| >= min_displacement (frame widths),
  * fast enough:     |dx| / dt >= min_speed (frame widths per second),
  * horizontal:      |dy| <= max_slope * |dx|,
  * one-directional: the x range of the stretch is at most 1.25 |dx|,
  * seen in at least min_frames detections,
which is at the latest the frame where the stroke ends (the pen is switched
off, leaves the view, stops or reverses), so the w_o frame goes out in the same
frame. The track is then latched: it emits nothing more until its stroke ends
(it stops, reverses or disappears for more than max_gap seconds), and no track
emits within refractory seconds of a swipe (debouncing).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from .config import SwipeConfig
from .detection import Candidate

RIGHT = "right"
LEFT = "left"
#: a new track continues one lost within max_gap when its motion run back
#: over the gap misses that track's last position by at most one frame's
#: gate_base plus this share of the distance run back (acceleration)
PARENT_GATE = 0.35


@dataclass(frozen=True)
class SwipeEvent:
    direction: str  # RIGHT or LEFT
    frame: int  # frame index where it was recognised
    t: float  # frame time, seconds
    x: float  # pen position at recognition, pixels
    y: float
    dx: float  # horizontal displacement of the stroke, pixels
    duration: float  # seconds of the stroke that qualified
    speed: float  # mean horizontal speed, frame widths per second
    track: int
    suppressed: bool = False  # inside the refractory time of a previous swipe


@dataclass
class Track:
    id: int
    # (frame, t, x, y) of each detection, the newest last
    history: deque = field(default_factory=lambda: deque(maxlen=256))
    vx: float = 0.0
    vy: float = 0.0
    last_t: float = 0.0
    last_frame: int = -1
    hits: int = 0
    latched: int = 0  # +1 after a right swipe, -1 after a left one, 0 free
    area: float = 0.0
    svx: float = 0.0  # velocity smoothed over 1/30 s (pixels/s)
    svy: float = 0.0
    # tracks this one may continue (set at birth): (track, its detections
    # before this one's first, seen in that frame too), for a pen seen again
    # after a dropout
    parents: list[tuple["Track", list[tuple[int, float, float, float]], bool]] = field(default_factory=list)

    @property
    def x(self) -> float:
        return self.history[-1][2]

    @property
    def y(self) -> float:
        return self.history[-1][3]

    def predict(self, t: float) -> tuple[float, float]:
        dt = t - self.last_t
        return self.x + self.vx * dt, self.y + self.vy * dt


class SwipeClassifier:
    """Feed it one frame's candidates at a time; it returns the swipes."""

    def __init__(self, cfg: SwipeConfig, frame_width: int) -> None:
        if frame_width <= 0:
            raise ValueError("frame width must be > 0")
        self.cfg = cfg
        self.width = float(frame_width)
        self.tracks: list[Track] = []
        self._next_id = 1
        self._last_emit_t = -math.inf
        self.ended_tracks = 0
        self._last_t: float | None = None
        self.frame_period = 0.0  # seconds, smoothed over the frames seen
        self._absorbed: list[Track] = []  # lost tracks a new one continues

    # ------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every track (a new video, or the camera came back)."""
        self.tracks.clear()
        self._last_emit_t = -math.inf
        self._last_t = None
        self.frame_period = 0.0

    def pen(self) -> Track | None:
        """The track most likely to be the pen: moving, long-lived, fresh."""
        best, best_score = None, -1.0
        for tr in self.tracks:
            if len(tr.history) == 0:
                continue
            speed = math.hypot(tr.vx, tr.vy) / self.width
            score = tr.hits + 50.0 * speed + (100.0 if tr.latched else 0.0)
            if tr.last_frame == self._frame and score > best_score:
                best, best_score = tr, score
        return best

    _frame = -1

    def update(self, frame: int, t: float, candidates: list[Candidate]) -> list[SwipeEvent]:
        cfg = self.cfg
        W = self.width
        self._frame = frame
        if self._last_t is not None and t > self._last_t:
            dt = t - self._last_t
            # the camera's frame period (a slow camera needs a longer dropout bridge)
            self.frame_period = dt if self.frame_period == 0 else 0.9 * self.frame_period + 0.1 * min(dt, 0.5)
        self._last_t = t
        # tracks unseen for longer than max_gap (at least one dropped frame
        # at any frame rate): pen off or out of view, the stroke ends (a
        # latched track is released with it)
        max_gap = max(cfg.max_gap, 2.5 * self.frame_period)
        alive = [tr for tr in self.tracks if t - tr.last_t <= max_gap + 1e-9]
        self.ended_tracks += len(self.tracks) - len(alive)
        self.tracks = alive

        # greedy nearest-prediction association within each track's gate
        pairs: list[tuple[float, int, int]] = []
        for ti, tr in enumerate(self.tracks):
            px, py = tr.predict(t)
            dt = t - tr.last_t
            # gate_base is the slack of one 30 fps frame: a slower camera's is larger
            gate = (cfg.gate_base * W * max(1.0, self.frame_period * 30.0)
                    + cfg.gate_speed * math.hypot(tr.vx, tr.vy) * dt)
            narrow = gate
            if tr.hits < 3 or len(tr.history) == 2:
                # new, or just set off from a stop: its speed is not known yet
                # (not a still track back after a dropout: blinking LEDs)
                gate += cfg.gate_young * W
            for ci, c in enumerate(candidates):
                d = math.hypot(c.x - px, c.y - py)
                if d > gate:
                    continue
                if d > narrow and tr.hits < 3 and not 0.25 * tr.area <= c.area <= 4.0 * tr.area:
                    # a far jump of a new track onto a blob of another size:
                    # another object (specks at the threshold hop about)
                    continue
                pairs.append((d, ti, ci))
        pairs.sort()
        used_t: set[int] = set()
        used_c: set[int] = set()
        updated: list[Track] = []
        owner_area: dict[int, float] = {}  # blob -> area of the established track that took it
        seen_t: set[int] = set()
        for d, ti, ci in pairs:
            if ti in used_t:
                continue
            first = ti not in seen_t  # pairs are sorted: this is the track's nearest blob
            seen_t.add(ti)
            if ci in used_c:
                tr = self.tracks[ti]
                if first and self._merged(candidates[ci], owner_area.get(ci), tr) and tr.last_frame == frame - 1:
                    # the pen merged with a light (passing over it, or setting
                    # off beside it): share the blob rather than stall or jump
                    # to a worse one (back onto another light)
                    used_t.add(ti)
                    self._observe(tr, frame, t, candidates[ci])
                    updated.append(tr)
                continue
            used_t.add(ti)
            used_c.add(ci)
            tr = self.tracks[ti]
            if tr.hits >= 3:
                owner_area[ci] = tr.area
            self._observe(tr, frame, t, candidates[ci])
            updated.append(tr)
        # a moving track, seen in the previous frame, whose blob merged with
        # another one right where it was predicted (the pen passing over a
        # lamp) shares that blob for this frame instead of stalling
        # (or farther, within its gate, when the blob grew on the track that
        # took it: the pen merging with a lamp as it passes)
        for d, ti, ci in pairs:
            tr = self.tracks[ti]
            if ti in used_t or tr.last_frame != frame - 1 or math.hypot(tr.vx, tr.vy) < cfg.still_speed * W:
                continue
            if d > cfg.gate_base * W and not self._merged(candidates[ci], owner_area.get(ci), tr):
                continue
            used_t.add(ti)
            self._observe(tr, frame, t, candidates[ci])
            updated.append(tr)
        for o in self._absorbed:
            if o in self.tracks:
                self.tracks.remove(o)
                self.ended_tracks += 1
        self._absorbed.clear()
        for ci, c in enumerate(candidates):
            if ci in used_c:
                continue
            if len(self.tracks) >= cfg.max_tracks:
                # replace the stalest track not seen in this frame
                stale = [tr for tr in self.tracks if tr.last_frame != frame]
                if not stale:
                    break
                victim = min(stale, key=lambda tr: tr.last_t)
                self.tracks.remove(victim)
                self.ended_tracks += 1
            tr = Track(id=self._next_id)
            self._next_id += 1
            tr.history.append((frame, t, c.x, c.y))
            tr.last_t, tr.last_frame, tr.hits, tr.area = t, frame, 1, c.area
            # every track seen within max_gap may be where this blob came
            # from (judged at the second detection, once its velocity is known)
            tr.parents = [(o, [h for h in o.history if h[1] < t], o.last_frame == frame) for o in self.tracks
                          if t - o.last_t <= max_gap + 1e-9]
            self.tracks.append(tr)

        events: list[SwipeEvent] = []
        found = [(tr, q) for tr in updated if (q := self._qualify(tr, t)) is not None]
        for tr, (dx, dur, speed) in found:
            if tr.latched:
                continue  # a mirror image of a stronger swipe in this frame
            rival = self._mirror_of(tr, dx, t, updated)
            if rival is not None and rival.area > tr.area:
                # the same stroke seen mirrored (a reflection in glass beside
                # the pen): the brighter, larger blob is the pen
                tr.latched = 1 if dx > 0 else -1
                continue
            if rival is not None:
                rival.latched = -1 if dx > 0 else 1
            events.append(self._emit(tr, frame, t, dx, dur, speed))
        return events

    @staticmethod
    def _merged(c: Candidate, owner_area: float | None, tr: Track) -> bool:
        """Is blob c (taken by a track of owner_area) the merge of that
        track's light with tr's? It holds about both areas."""
        return owner_area is not None and c.area > owner_area + 0.5 * tr.area and c.area > 1.15 * tr.area

    # ------------------------------------------------------------------
    def _observe(self, tr: Track, frame: int, t: float, c: Candidate) -> None:
        cfg = self.cfg
        dt = t - tr.last_t
        if dt > 0:
            # velocity from the current and the previous state (paper 2.2)
            tr.vx = (c.x - tr.x) / dt
            tr.vy = (c.y - tr.y) / dt
            # for the stop test, smoothed over 1/30 s: at 60 fps a pixel of
            # centroid jitter is already a tenth of a width per second
            a = min(1.0, dt * 30.0)
            tr.svx += a * (tr.vx - tr.svx)
            tr.svy += a * (tr.vy - tr.svy)
        tr.history.append((frame, t, c.x, c.y))
        tr.last_t, tr.last_frame = t, frame
        tr.hits += 1
        if tr.hits == 2 and tr.parents:
            self._continue_parent(tr)
        # smoothed: a blob shared in a merge must not make two tracks equal
        tr.area = 0.7 * tr.area + 0.3 * c.area
        speed = math.hypot(tr.svx, tr.svy) / self.width
        reversed_ = tr.latched != 0 and tr.svx * tr.latched < 0 and abs(tr.svx) / self.width >= cfg.still_speed
        if speed < cfg.still_speed or reversed_:
            # the pen stopped (or turned back): a stroke ends here and the
            # next one starts from this point
            tr.latched = 0
            last = tr.history[-1]
            tr.history.clear()
            tr.history.append(last)
        # drop history older than max_duration
        while len(tr.history) > 1 and t - tr.history[0][1] > cfg.max_duration:
            tr.history.popleft()

    def _continue_parent(self, tr: Track) -> None:
        """A new track at its second detection: if its motion, run back over
        the gap, leads to where another track was last seen (within max_gap),
        it is that object seen again (a pen that set off while hidden by the
        hand for a frame or more, or split off a lamp it was merged with):
        its stroke starts with that track's detections. Still blobs (a blinking LED, the next lamp)
        carry no motion back to anywhere and never continue another track."""
        cfg = self.cfg
        W = self.width
        parents, tr.parents = tr.parents, []
        (f1, t1, x1, y1), (_, t2, x2, y2) = tr.history[0], tr.history[1]
        vx, vy = (x2 - x1) / (t2 - t1), (y2 - y1) / (t2 - t1)
        v = math.hypot(vx, vy)
        if v < cfg.min_speed * W:
            return
        slack = cfg.gate_base * W * max(1.0, self.frame_period * 30.0)
        best = None
        for o, hist, live in parents:
            if not hist:
                continue
            fl, tl, xl, yl = hist[-1]
            if not live and f1 - fl < 2:
                # gone in the very frame this one appeared, no frame missed:
                # a jump no hand makes, not a pen seen again
                continue
            gap = t1 - tl
            # the hidden stretch: no faster than the pen is seen moving now
            # (it accelerates from a standstill), and within the dropout a
            # track survives
            if gap <= 0 or math.hypot(x1 - xl, y1 - yl) > 1.25 * v * gap + slack:
                continue
            # its motion run back over the gap, within one frame's slack plus
            # a share of the distance for the acceleration
            d = math.hypot(x1 - vx * gap - xl, y1 - vy * gap - yl)
            gate = slack + PARENT_GATE * v * gap
            if d <= gate and (best is None or d / gate < best[0]):
                best = (d / gate, o, hist)
        if best is None:
            return
        _, o, hist = best
        if o.latched and o.latched * vx > 0:
            tr.latched = o.latched  # its swipe was emitted already
        tr.history.extendleft(reversed(hist[-(tr.history.maxlen - 2):]))
        if o.last_t < t1:
            self._absorbed.append(o)  # not seen since: it is this track now

    def _mirror_of(self, tr: Track, dx: float, t: float, updated: list[Track]) -> Track | None:
        """Another track seen in this frame making the opposite stroke at the
        same time (relaxed thresholds: a reflection is dimmer and may be
        partly lost), or None."""
        best = None
        for o in updated:
            if o is tr:
                continue
            if o.latched:
                # already judged the weaker image of this stroke, or emitted
                # its own: a rival while it keeps moving against tr
                if o.latched * dx >= 0 or o.vx * dx >= 0 or abs(o.vx) < self.cfg.min_speed * 0.6 * self.width:
                    continue
            else:
                q = self._qualify(o, t, relax=0.6)
                if q is None or q[0] * dx >= 0:
                    continue
            if best is None or o.area > best.area:
                best = o
        return best

    def _emit(self, tr: Track, frame: int, t: float, dx: float, dur: float, speed: float) -> SwipeEvent:
        cfg = self.cfg
        _, _, xn, yn = tr.history[-1]
        direction = RIGHT if dx > 0 else LEFT
        tr.latched = 1 if dx > 0 else -1
        suppressed = t - self._last_emit_t < cfg.refractory
        if not suppressed:
            self._last_emit_t = t
        return SwipeEvent(direction, frame, t, xn, yn, dx, dur, speed, tr.id, suppressed)

    def _qualify(self, tr: Track, t: float, relax: float = 1.0) -> tuple[float, float, float] | None:
        """The newest stretch of the track that makes a swipe: (dx pixels,
        seconds, widths/s), or None. relax < 1 scales the displacement and
        speed thresholds down (for the mirror test)."""
        cfg = self.cfg
        if tr.latched or len(tr.history) < cfg.min_frames:
            return None
        W = self.width
        hist = tr.history
        _, _, xn, yn = hist[-1]
        min_dx = cfg.min_displacement * W * relax
        n = len(hist)
        # scan the stretch start backwards from the newest detection, keeping
        # the x range of the stretch (one-directional check)
        lo = hi = xn
        best = None
        for i in range(n - 2, -1, -1):
            _, ti, xi, yi = hist[i]
            lo = min(lo, xi)
            hi = max(hi, xi)
            if n - i < cfg.min_frames:
                continue
            dx = xn - xi
            adx = abs(dx)
            if adx < min_dx:
                continue
            if hi - lo > 1.25 * adx:
                break  # went back and forth: older starts cannot be one-way
            dur = t - ti
            if dur <= 0:
                continue
            if abs(yn - yi) > cfg.max_slope * adx:
                continue
            speed = adx / dur / W
            if speed >= cfg.min_speed * relax:
                best = (dx, dur, speed)
                break
        return best

"""What a recorder stored of a stamped sample stream: repeats, gaps, acknowledgement cadence.

Pure bookkeeping (no ROS) shared by every recorder of the twin (the orbit viewer, the
rosbag2 recorder, the demo's own client). The model stamps sample ``k`` with ``k dt`` and
repeats sample 0 during the lockstep handshake, so a recorder

- stores a sample only if its stamp is newer than the newest stored one (:meth:`accept`;
  the handshake's repeats and any replay are counted, not stored);
- counts the samples missing between two stored stamps (a jump of ``n dt`` is ``n - 1``
  missing samples) and remembers the first such gap;
- acknowledges the newest stored stamp (the recorder-ack protocol of
  ``docs/twin_contract.md``): at once for the first sample, then whenever
  ``ack_every`` samples were stored since the last ack or ``ack_period`` seconds passed,
  and again every ``heartbeat`` seconds while nothing new comes (an ack sent before the
  model's reader matched is lost: the repeat reaches it);
- takes a stamp 0 after later ones for a restarted model (a new run: ``restarts``), not
  for a repeat, and goes on counting from it.

The sample period is given (``dt_ns``) or read off the stream as the smallest spacing of
two stored stamps; the gap count is exact either way, because every spacing is kept as a
count per distinct value (a healthy stream has one value, ``dt``).
"""

from __future__ import annotations

from collections import Counter

ACK_PERIOD = 0.01  # s: at most one ack per this wall time while samples arrive...
ACK_EVERY = 200  # ...but at least one per this many stored samples
HEARTBEAT = 0.5  # s: the newest ack again while nothing new is stored


def stamp_ns(sec: int, nanosec: int) -> int:
    """A ROS time stamp (sec, nanosec) as integer nanoseconds."""
    return int(sec) * 1_000_000_000 + int(nanosec)


class SampleLedger:
    """Stored samples of one stream, by stamp [ns]; times given to the ack methods are any
    monotonic wall clock in seconds."""

    def __init__(self, dt_ns: int | None = None, ack_period: float = ACK_PERIOD,
                 ack_every: int = ACK_EVERY, heartbeat: float = HEARTBEAT) -> None:
        if dt_ns is not None and dt_ns <= 0:
            raise ValueError(f"dt_ns: must be > 0 ns, got {dt_ns}")
        if ack_period <= 0 or ack_every < 1:
            raise ValueError(f"ack_period > 0 s and ack_every >= 1 needed, got "
                             f"{ack_period}, {ack_every}")
        self._dt_ns = dt_ns
        self.ack_period = float(ack_period)
        self.ack_every = int(ack_every)
        self.heartbeat = float(heartbeat)
        self.restarts = 0
        self.stored = 0
        self.repeats = 0
        self.first_ns: int | None = None
        self.newest_ns: int | None = None
        self._spacings: Counter[int] = Counter()
        self._first_at: dict[int, int] = {}  # spacing -> stamp before its first occurrence
        self.acked_ns: int | None = None
        self._since_ack = 0
        self._t_ack: float | None = None

    # ---------------------------------------------------------------- samples

    def accept(self, stamp: int) -> bool:
        """True if the sample stamped ``stamp`` [ns] is new (store it), False for a repeat
        or an older stamp (drop it)."""
        if self.newest_ns is not None and stamp <= self.newest_ns:
            if stamp != 0 or self.newest_ns == 0:
                self.repeats += 1
                return False
            self.restarts += 1  # sample 0 again after later ones: a new run begins
            self.newest_ns = None
            self.acked_ns = None
        if self.newest_ns is None:
            if self.first_ns is None:
                self.first_ns = stamp
        else:
            gap = stamp - self.newest_ns
            self._spacings[gap] += 1
            self._first_at.setdefault(gap, self.newest_ns)
        self.newest_ns = stamp
        self.stored += 1
        self._since_ack += 1
        return True

    @property
    def dt_ns(self) -> int | None:
        """The sample period [ns]: given, or the smallest spacing seen (None before two
        samples)."""
        if self._dt_ns is not None:
            return self._dt_ns
        return min(self._spacings) if self._spacings else None

    def _missing_per_spacing(self) -> dict[int, int]:
        dt = self.dt_ns
        if dt is None:
            return {}
        return {s: round(s / dt) - 1 for s in self._spacings if round(s / dt) > 1}

    @property
    def missing(self) -> int:
        """Samples absent between the first and the newest stored stamp."""
        return sum(self._spacings[s] * m for s, m in self._missing_per_spacing().items())

    @property
    def gaps(self) -> int:
        """Number of jumps over one or more samples."""
        return sum(self._spacings[s] for s in self._missing_per_spacing())

    def first_gap(self) -> tuple[int, int] | None:
        """(stamp [ns] of the last sample stored before the first gap, samples missing
        there), or None without a gap."""
        per = self._missing_per_spacing()
        if not per:
            return None
        s = min(per, key=lambda g: self._first_at[g])
        return self._first_at[s], per[s]

    # ---------------------------------------------------------------- acks

    def ack_due(self, now: float) -> bool:
        """After :meth:`accept`: whether to acknowledge the newest stored stamp now (the
        first sample at once, then by count or by time)."""
        if self.newest_ns is None or self.newest_ns == self.acked_ns:
            return False
        return (self.acked_ns is None or self._since_ack >= self.ack_every
                or self._t_ack is None or now - self._t_ack >= self.ack_period)

    def pending(self) -> bool:
        """A stored sample not acknowledged yet (a periodic timer acks it: the last
        samples of a run come without a successor)."""
        return self.newest_ns is not None and self.newest_ns != self.acked_ns

    def heartbeat_due(self, now: float) -> bool:
        """For a periodic timer: an ack is pending, or the last one is ``heartbeat`` s
        old (sent again)."""
        if self.newest_ns is None:
            return False
        return self.pending() or self._t_ack is None or now - self._t_ack >= self.heartbeat

    def acked(self, now: float) -> int:
        """Record that the newest stored stamp was acknowledged at ``now``; returns it."""
        if self.newest_ns is None:
            raise ValueError("nothing stored to acknowledge")
        self.acked_ns = self.newest_ns
        self._since_ack = 0
        self._t_ack = now
        return self.acked_ns

    # ---------------------------------------------------------------- report

    def summary(self) -> dict:
        """Plain (JSON-ready) account: stored, repeats, first/newest stamp, dt, missing,
        gaps and the first gap."""
        gap = self.first_gap()
        return {"stored": self.stored, "repeats": self.repeats, "restarts": self.restarts,
                "first_ns": self.first_ns,
                "newest_ns": self.newest_ns, "dt_ns": self.dt_ns, "missing": self.missing,
                "gaps": self.gaps,
                "first_gap": None if gap is None else {"after_ns": gap[0], "missing": gap[1]}}

    def describe(self) -> str:
        """One line for a log."""
        if self.newest_ns is None:
            return "no sample stored"
        text = (f"{self.stored} samples stored (stamps {self.first_ns * 1e-9:.6g}-"
                f"{self.newest_ns * 1e-9:.6g} s), {self.repeats} repeats dropped, "
                + (f"{self.restarts} model restarts, " if self.restarts else ""))
        gap = self.first_gap()
        if gap is None:
            return text + "no gap"
        return text + (f"{self.missing} samples missing in {self.gaps} gaps, the first "
                       f"{gap[1]} after stamp {gap[0] * 1e-9:.6g} s")

"""State-space realisation and interconnection of the loop's SISO blocks (eq. 22-23).

The paper asks for a minimal realisation of each block (eq. 9-13) in
controllable canonical form, then series and feedback connections, read here as
in python-control.
"""

from __future__ import annotations

from .transfer_function import StateSpace, TransferFunction

__all__ = ["feedback", "realise", "series"]


def realise(tf: TransferFunction) -> StateSpace:
    """Controllable canonical (companion) realisation of ``tf``, same as
    ``tf.to_state_space()``; minimal when num and den are coprime."""
    return tf.to_state_space()


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``first`` then ``second``: ``second``'s input is ``first``'s output."""
    return first.series(second)


def feedback(forward: StateSpace, back: StateSpace, sign: int = -1) -> StateSpace:
    """``forward`` with ``back`` in the return path, ``u = r + sign * back(y)``."""
    return forward.feedback(back, sign)

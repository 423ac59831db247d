"""A sequence of gestures in time (pure, no rclpy): which step is due, and how the steps ended."""

from __future__ import annotations

from .library import Sequence, SequenceStep
from .motion import MoveOutcome


class SequenceRun:
    """Steps one after the other: the next is due ``hold_s`` after the current one has settled (or
    timed out); a step that did not reach its targets does not stop the sequence, but its answer
    says so."""

    def __init__(self, sequence: Sequence) -> None:
        self.sequence = sequence
        self._index = 0
        self._next_due_s: float | None = None
        self.outcomes: list[MoveOutcome] = []

    @property
    def step(self) -> SequenceStep:
        """The step under way."""
        return self.sequence.steps[self._index]

    @property
    def finished(self) -> bool:
        return len(self.outcomes) == len(self.sequence.steps) and self._next_due_s is None

    def settled(self, outcome: MoveOutcome, time_s: float) -> None:
        """The current step's move has its outcome at ``time_s``; the next is due after its hold."""
        self.outcomes.append(outcome)
        self._next_due_s = time_s + self.step.hold_s

    def next_due(self, time_s: float) -> SequenceStep | None:
        """The next step, once due at ``time_s`` (None while the current one moves or holds, or at
        the end: then ``finished``)."""
        if self._next_due_s is None or time_s < self._next_due_s:
            return None
        self._next_due_s = None
        if self._index + 1 == len(self.sequence.steps):
            return None
        self._index += 1
        return self.step

    def summary(self) -> tuple[bool, str]:
        """(every step reached, e.g. 'counting: 10 steps, 9 reached; not reached: number_8 (...)');
        a last step that grasped says what holds: the hand is left holding it."""
        missed = [outcome for outcome in self.outcomes if not outcome.reached]
        text = f"{self.sequence.name}: {len(self.outcomes)} steps, {len(self.outcomes) - len(missed)} reached"
        if missed:
            text += "; " + "; ".join(outcome.summary() for outcome in missed)
        last = self.outcomes[-1] if self.outcomes else None
        if last is not None and last.reached and last.held:
            text += f"; {last.gesture}: grasped, held by contact: {', '.join(last.held)}"
        return not missed and len(self.outcomes) == len(self.sequence.steps), text

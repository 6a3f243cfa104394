"""What an episode's runtime records: the time split, the VLM calls and the trajectory."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

PHASES = ("moving", "waiting_vlm", "verifying", "idle")


@dataclass(frozen=True)
class VLMCall:
    """One VLM call: its kind, when it was issued and answered (clock seconds), its tokens,
    the latency it took, and its error (None on success)."""

    kind: str
    issued: float
    answered: float
    input_tokens: int
    output_tokens: int
    error: str | None = None


@dataclass
class EpisodeRecord:
    """One episode of the runtime.

    trajectory: (t, x, y, yaw) after every tick, starting at the start pose. times: seconds per
    phase: moving (the robot was commanded to move while searching), waiting_vlm (standing
    still with a VLM answer pending), verifying (close-range verification), idle (anything
    else). end_reason: "stop", "gave_up", "step_limit" or "error", with `reason`.
    """

    trajectory: list[tuple[float, float, float, float]] = field(default_factory=list)
    times: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))
    calls: list[VLMCall] = field(default_factory=list)
    end_reason: str = "error"
    reason: str = ""
    ticks: int = 0
    steps: float = 0.0
    replans: int = 0
    frames: int = 0

    @property
    def total_time(self) -> float:
        return self.trajectory[-1][0] - self.trajectory[0][0] if self.trajectory else 0.0

    @property
    def tokens(self) -> int:
        return sum(c.input_tokens + c.output_tokens for c in self.calls)

    @property
    def vlm_seconds(self) -> float:
        return sum(c.answered - c.issued for c in self.calls)

    @property
    def idle_fraction(self) -> float:
        """Fraction of the search time spent standing still waiting for the VLM."""
        total = self.total_time
        return self.times["waiting_vlm"] / total if total > 0 else 0.0

    def poses(self) -> np.ndarray:
        """(T, 3) [x, y, yaw] of the trajectory."""
        return np.array([row[1:] for row in self.trajectory], dtype=float).reshape(-1, 3)

    def to_dict(self) -> dict:
        data = asdict(self)
        data.pop("trajectory")
        data.update(
            total_time=self.total_time,
            tokens=self.tokens,
            vlm_seconds=self.vlm_seconds,
            idle_fraction=self.idle_fraction,
            vlm_calls=len(self.calls),
        )
        return data

"""What the verifier reports: typed violations and the report that holds them."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Violation:
    kind: str
    """'collision' | 'joint-limit' | 'velocity-limit' | 'acceleration-limit' | 'jerk-limit' |
    'task' | 'object' | 'file'."""
    time_s: float | None
    what: str
    robots: tuple[str, ...] = ()
    """The robots the violation is about (empty when none is to blame, e.g. a missing task)."""
    pair: tuple[str, str] | None = None
    """Collisions: the two geometries in contact ('robot:link', obstacle or object name)."""

    def __str__(self) -> str:
        at = f" at t={self.time_s:.3f} s" if self.time_s is not None else ""
        return f"{self.kind}{at}: {self.what}"


@dataclass(frozen=True)
class VerificationReport:
    violations: tuple[Violation, ...]
    samples: int
    resolution_s: float
    seconds: float

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self, limit: int = 10) -> str:
        if self.ok:
            return f"verified: no violation in {self.samples} samples at {self.resolution_s * 1000:.1f} ms"
        lines = [f"{len(self.violations)} violation(s):"] + [f"  {v}" for v in self.violations[:limit]]
        if len(self.violations) > limit:
            lines.append(f"  ... and {len(self.violations) - limit} more")
        return "\n".join(lines)

"""What the verifier reports: typed violations, the clearance reached per pair class, and
the report that holds them."""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Violation:
    kind: str
    """'collision' | 'clearance' | 'contact' | 'joint-limit' | 'velocity-limit' |
    'acceleration-limit' | 'jerk-limit' | 'task' | 'stroke' | 'object' | 'file'."""
    time_s: float | None
    what: str
    robots: tuple[str, ...] = ()
    """The robots the violation is about (empty when none is to blame, e.g. a missing task)."""
    pair: tuple[str, str] | None = None
    """Collisions and clearances: the two geometries ('robot:link', obstacle or object name)."""

    def __str__(self) -> str:
        at = f" at t={self.time_s:.3f} s" if self.time_s is not None else ""
        return f"{self.kind}{at}: {self.what}"


@dataclass
class ClearanceRecord:
    """How near the pairs of one class came: measured at the instants looked at, and proven
    over continuous time."""

    pair_class: str
    """'self' | 'arm-arm' | 'arm-obstacle' | 'arm-object' | 'object-obstacle' | 'object-object'."""
    required_m: float = 0.0
    """The clearance the class must keep [m] (0 for links of one arm)."""
    min_m: float = math.inf
    """The smallest distance measured (FCL) [m]; inf when no pair of the class came near."""
    pair: tuple[str, str] | None = None
    time_s: float | None = None
    certified_m: float = math.inf
    """The smallest distance the proof guarantees anywhere in between [m]."""

    def note(self, d: float, a: str, b: str, t: float) -> None:
        if d < self.min_m:
            self.min_m, self.pair, self.time_s = float(d), (a, b), float(t)

    def bound(self, d: float) -> None:
        self.certified_m = min(self.certified_m, float(d))

    def as_dict(self) -> dict:
        fin = (lambda x: None if not math.isfinite(x) else round(x, 6))
        return {"required_m": self.required_m, "min_m": fin(self.min_m),
                "pair": list(self.pair) if self.pair else None,
                "time_s": None if self.time_s is None else round(self.time_s, 4),
                "certified_min_m": fin(self.certified_m)}

    def describe(self, proven: bool) -> str:
        if not math.isfinite(self.min_m):
            return f"{self.pair_class}: never within {self.required_m * 1000 + 20:g} mm"
        where = f"{self.pair[0]} / {self.pair[1]} at {self.time_s:.3f} s"
        if proven and math.isfinite(self.certified_m):
            where += f"; proven >= {max(self.certified_m, 0) * 1000:.1f} mm throughout"
        return f"{self.pair_class}: {self.min_m * 1000:.1f} mm ({where})"


@dataclass(frozen=True)
class VerificationReport:
    violations: tuple[Violation, ...]
    samples: int
    resolution_s: float
    seconds: float
    clearance_m: float = 0.0
    """The clearance checked [m]."""
    clearances: tuple[ClearanceRecord, ...] = field(default_factory=tuple)
    """Per pair class, how near its pairs came."""
    certified: bool = False
    """Every interval between the instants looked at was proven to keep the clearance."""
    intervals: int = 0
    distance_queries: int = 0

    @property
    def ok(self) -> bool:
        return not self.violations

    def clearance_table(self) -> dict:
        return {r.pair_class: r.as_dict() for r in self.clearances}

    def summary(self, limit: int = 10) -> str:
        if self.ok:
            lines = [f"verified: no violation in {self.samples} samples at {self.resolution_s * 1000:.1f} ms"
                     + (f"; certified collision-free and {self.clearance_m * 1000:g} mm clear over continuous time"
                        if self.certified else "")]
        else:
            lines = [f"{len(self.violations)} violation(s):"] + [f"  {v}" for v in self.violations[:limit]]
            if len(self.violations) > limit:
                lines.append(f"  ... and {len(self.violations) - limit} more")
        lines += [f"  nearest {r.describe(self.certified)}" for r in self.clearances
                  if r.pair_class != "self" and math.isfinite(r.min_m)]
        return "\n".join(lines)

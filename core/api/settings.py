"""What `solve` is asked and what it returns: `SolveSettings`, the one set of options the CLI
and the app fill in, and `SolveResult`."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from core.io.export import DEFAULT_RATE_HZ, finite_or_none
from core.io.scenario import Scenario
from core.model.budget import Deadline
from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.schedule import Schedule
from core.search.descent import Progress
from core.search.sequence import Evaluation
from core.verify.verifier import VerificationReport

METHODS = ("descent", "greedy", "single-arm")
SERIAL_UP_TO_ARMS = 2
"""With more arms than this, the default is free order: under the serial rule one arm's wait
holds up every pair after it, of every arm, and with four arms taking turns around one
drawing that made plans twice as long as free order did."""
CSV_COLUMNS = ("position", "velocity", "acceleration")


@dataclass(frozen=True)
class SolveSettings:
    """Everything a run of `solve` can be asked; the CLI's options and the app's sidebar fill
    in the same fields."""

    method: str = "descent"
    """'descent' (the search), 'greedy' or 'single-arm'."""
    time_limit_s: float = 60.0
    """A descent's whole wall-clock budget: baselines, search, verification, smoothing and
    the files all fit in it; what did not fit is skipped and said in `notes`."""
    seed: int = 0
    """Every random choice flows from it."""
    max_evaluations: int | None = None
    """Stop the search after this many sequences (then the plan is the same on any machine)."""
    workers: int = 1
    """Processes evaluating sequences in parallel (with `ray_address`: Ray actors)."""
    ray_address: str | None = None
    """Evaluate on Ray: 'local', 'auto' or 'HOST:PORT' (`core.search.ray_pool`)."""
    baselines: bool = True
    """Also compute the greedy and single-arm baselines (a descent never returns worse)."""
    smooth: bool = True
    """Smooth the chosen plan where the verifier agrees."""
    shortcut: bool = True
    """Then shortcut its slow motions and re-time it on its plan graph
    (`core.execution.shortcut`), kept only when verified and earlier."""
    serial: bool | None = None
    """True: each pair of a sequence finishes no earlier than the one before it (the paper's
    rule); False: only after its arm's previous task and the precedence (`Problem.serial`);
    None: the serial rule up to `SERIAL_UP_TO_ARMS` arms, free order beyond (`serial_for`)."""
    pose_options: int = 1
    """Goals kept per task and arm; a held-up pair is also planned to the others."""
    clearance_m: float | None = None
    """How far every arm keeps from the other arms, the obstacles and the objects, the
    tasks' designed contacts aside [m]; None: the scenario's `clearance_mm`, else
    `DEFAULT_CLEARANCE_M`."""
    out_dir: str | None = None
    """Write the result files there (`write`); None: write nothing."""
    rate_hz: float = DEFAULT_RATE_HZ
    """Rows per second of trajectories.csv."""
    csv_columns: tuple[str, ...] = ("position",)
    """What trajectories.csv holds per joint, of `CSV_COLUMNS`."""
    png: bool = True
    """Also write makespan.png (needs a headless chromium)."""
    ros2: bool = True
    """Also write ros2_bag/, the plan as ROS 2 messages in an MCAP rosbag2 (`core.io.ros2`)."""
    schedule: bool = True
    """Also write schedule.json, the plan graph that keeps the arms apart whatever their
    timing (`core.execution.graph`)."""

    def __post_init__(self):
        def bad(name, why):
            raise CoreError(f"solve settings: {name} {why}")

        if self.method not in METHODS:
            bad("method", f"'{self.method}' is unknown; choose one of: {', '.join(METHODS)}")
        if not self.time_limit_s > 0:
            bad("time_limit_s", f"must be positive, not {self.time_limit_s}")
        if self.workers < 1:
            bad("workers", f"must be at least 1, not {self.workers}")
        if self.max_evaluations is not None and self.max_evaluations < 1:
            bad("max_evaluations", f"must be at least 1, not {self.max_evaluations}")
        if self.pose_options < 1:
            bad("pose_options", f"must be at least 1, not {self.pose_options}")
        if self.clearance_m is not None and not self.clearance_m >= 0:
            bad("clearance_m", f"must be 0 or more, not {self.clearance_m}")
        if not self.rate_hz > 0:
            bad("rate_hz", f"must be positive, not {self.rate_hz}")
        if not self.csv_columns or any(c not in CSV_COLUMNS for c in self.csv_columns):
            bad("csv_columns", f"{list(self.csv_columns)} must be some of {', '.join(CSV_COLUMNS)}")

    def serial_for(self, n_arms: int) -> bool:
        """The finishing rule a run with `n_arms` arms plans under (see `serial`)."""
        return self.serial if self.serial is not None else n_arms <= SERIAL_UP_TO_ARMS


@dataclass
class SolveResult:
    """What `solve` found: the plan, its verification, the baselines and the bound, the
    search's log, and (when written) the files."""

    scenario: Scenario
    settings: SolveSettings
    plan: Plan | None
    evaluation: Evaluation | None
    report: VerificationReport | None
    """The verifier's report on `plan` (None without a plan)."""
    lower_bound: float
    greedy: Evaluation | None
    single_arm: Evaluation | None
    clearance_m: float
    """The clearance planned for and verified [m]."""
    log: list[Progress] = field(default_factory=list)
    evaluations: int = 0
    cache_hit_rate: float = 0.0
    seconds: float = 0.0
    smoothing: str = ""
    shortcutting: str = ""
    """What graph shortcutting did ('' when it did not run)."""
    notes: list[str] = field(default_factory=list)
    stopped: str = ""
    """Why the run was stopped early ('' if it was not): `Stop.reason` ('SIGINT', 'SIGTERM',
    'stopped'); the plan is the best found by then."""
    deadline: Deadline = Deadline()
    """By when a descent's budget is used up (what `write` may skip after)."""
    out_dir: str | None = None
    """Where `write` put the files (None: not written)."""
    files: list[str] = field(default_factory=list)
    """The files written there."""
    csv_report: VerificationReport | None = None
    """The verifier's report on trajectories.csv as written (None: not written)."""
    summary: dict = field(default_factory=dict)
    schedule: Schedule | None = None
    """The plan graph written as schedule.json (None: not made)."""
    """summary.json's content (empty until written)."""

    @property
    def method(self) -> str:
        return self.settings.method

    @property
    def seed(self) -> int:
        return self.settings.seed

    @property
    def makespan(self) -> float:
        return self.plan.makespan if self.plan is not None else math.inf

    @property
    def verified(self) -> bool:
        """The plan passed the verifier, and so did trajectories.csv if it was written."""
        plan_ok = self.plan is not None and self.report is not None and self.report.ok
        return plan_ok and (self.out_dir is None or (self.csv_report is not None and self.csv_report.ok))

    def why_not_verified(self) -> str:
        """What failed: '' when verified; else no plan, the plan's violations, or the CSV's."""
        if self.verified:
            return ""
        if self.plan is None or self.report is None:
            return "no plan"
        if not self.report.ok:
            return self.report.summary()
        return "trajectories.csv: " + "; ".join(str(v) for v in self.csv_report.violations[:3])

    @property
    def certified(self) -> bool:
        """Verified, and proven collision-free and clear over continuous time (plan and CSV)."""
        return self.verified and self.report.certified and (self.csv_report is None or self.csv_report.certified)

    @property
    def greedy_makespan(self) -> float | None:
        """The greedy baseline's makespan; None when it was not run or found no plan."""
        return complete_makespan(self.greedy)

    @property
    def single_arm_makespan(self) -> float | None:
        """The best single arm's makespan; None when no arm reaches every task (or not run)."""
        return complete_makespan(self.single_arm)

    @property
    def gap(self) -> float:
        """Makespan over the lower bound (1.0 would be provably optimal; inf without a plan)."""
        return self.makespan / self.lower_bound if self.lower_bound > 0 and self.plan is not None else math.inf


def complete_makespan(ev: Evaluation | None) -> float | None:
    """A baseline's makespan for reports: None when it was not run or found no plan."""
    return finite_or_none(ev.makespan) if ev is not None and ev.ok else None

"""Drive cycles: traces (:mod:`.trace`), their energy per strategy (:mod:`.energy`), and
the closed loop driving them (:mod:`.closed_loop`)."""

from .energy import (
    CycleResult,
    KeptPhase,
    Phase,
    PhaseProfile,
    StrategyResult,
    evaluate_cycle,
    find_phases,
    linear_interval_energies,
    optimal_phase,
)
from .trace import (
    MAX_TRACE_BYTES,
    MAX_TRACE_DURATION_S,
    MAX_TRACE_ROWS,
    DriveCycle,
    cycle_names,
    load_cycle,
    load_trace,
    parse_trace,
)

__all__ = [
    "MAX_TRACE_BYTES",
    "MAX_TRACE_DURATION_S",
    "MAX_TRACE_ROWS",
    "CycleResult",
    "DriveCycle",
    "KeptPhase",
    "Phase",
    "PhaseProfile",
    "StrategyResult",
    "cycle_names",
    "evaluate_cycle",
    "find_phases",
    "linear_interval_energies",
    "load_cycle",
    "load_trace",
    "optimal_phase",
    "parse_trace",
]

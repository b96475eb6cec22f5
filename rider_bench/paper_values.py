"""The paper's published Tables I (urban) and II (marsh), as data, and the paper's method names.

Values are copied from the end of the RIDER paper. DT and TT are (mean, std) over the
successful runs; the paper prints (±0.00) where only one run succeeded and '-' where none did.
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_TRIALS = 5  # every cell of both tables is out of five runs

# The paper's five methods in the order its tables list them.
PAPER_PLANNERS = ("mppi-s", "mppi-g", "tral", "ecgm", "rider")

DISPLAY_NAMES = {
    "mppi-s": "MPPI-S",
    "mppi-g": "MPPI-G",
    "tral": "TRAL",
    "ecgm": "ECGM",
    "rider": "RIDER",
}

# Roman numeral of each world's table in the paper.
TABLE_NUMBERS = {"urban": "I", "marsh": "II"}

TABLE_CAPTIONS = {
    "urban": "Navigation in cluttered urban environments",
    "marsh": "Navigation over unstructured off-road environments",
}


@dataclass(frozen=True)
class PaperRow:
    failures: int  # FR, out of PAPER_TRIALS
    dt: tuple[float, float] | None  # (mean, std) metres; None where no run succeeded
    tt: tuple[float, float] | None  # (mean, std) seconds; None where no run succeeded

    @property
    def successes(self) -> int:
        return PAPER_TRIALS - self.failures


PAPER_TABLES: dict[str, dict[str, PaperRow]] = {
    # Table I: cluttered urban environment, 450 m route.
    "urban": {
        "mppi-s": PaperRow(4, (581.87, 0.00), (329.24, 0.00)),
        "mppi-g": PaperRow(2, (567.11, 16.04), (321.73, 11.56)),
        "tral": PaperRow(4, (552.98, 0.00), (306.11, 0.00)),
        "ecgm": PaperRow(3, (559.25, 11.98), (315.07, 7.80)),
        "rider": PaperRow(1, (569.23, 11.79), (273.21, 7.67)),
    },
    # Table II: unstructured off-road (marsh) environment, 300 m route, never trained on.
    "marsh": {
        "mppi-s": PaperRow(3, (393.16, 17.25), (252.03, 11.53)),
        "mppi-g": PaperRow(5, None, None),
        "tral": PaperRow(4, (380.07, 0.00), (207.11, 0.00)),
        "ecgm": PaperRow(3, (387.61, 12.68), (234.34, 5.35)),
        "rider": PaperRow(2, (414.02, 4.10), (199.97, 5.80)),
    },
}


def display_name(planner: str) -> str:
    """The paper's spelling for its five methods; any other planner keeps its registry name."""
    return DISPLAY_NAMES.get(planner, planner)


def planner_sort_key(planner: str) -> tuple[int, str]:
    """Paper methods first, in the paper's order, then every other planner alphabetically."""
    if planner in PAPER_PLANNERS:
        return (PAPER_PLANNERS.index(planner), "")
    return (len(PAPER_PLANNERS), planner)

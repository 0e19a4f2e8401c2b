"""Deprecated: the trade-off study is the package ``studies.tradeoffs`` (one module per study,
its typed results in ``studies.tradeoffs.schema``). This module re-exports its public names so
that ``python -m studies.suspension_tradeoffs ...`` and old imports keep working.

Reading a name here reads the package's value at import time: to change SPEEDS,
ROBUST_SPECTRA or SPREAD for a run, set them on ``studies.tradeoffs.common``.
"""
from __future__ import annotations

import warnings

from studies.tradeoffs.cli import config, main, write_outputs
from studies.tradeoffs.common import (CONSTRAINTS, DAMPER_COST, DEFAULT_BOUNDS, DEL_KEYS, FRAME_KEYS, KEYS,
                                      MOTOR_OBJECTIVE, OTHER_KEYS, PENALTY, PERTURBED, QUICK_NOTE,
                                      ROBUST_K, ROBUST_SPECTRA, SMALL_DAMPER, SPACES, SPEEDS, SPREAD,
                                      SYMBOLS, TABLE1, Evaluator, Space, cma_minimise, cma_optimum,
                                      damping_ratios, describe, spaces, table1_row)
from studies.tradeoffs.hysteretic import HYST_NAMES, hysteretic_gap, plot_hysteretic
from studies.tradeoffs.markdown import (baseline_table, offnominal_table, report, robust_search_table,
                                        robust_table, space_table, spectrum_table, td_table)
from studies.tradeoffs.nominal import baselines
from studies.tradeoffs.robust import (ScenarioSet, plot_robust, robust_objective, robust_optimum,
                                      robust_starts, robust_stats, scenario_set, spread_of)
from studies.tradeoffs.schema import Results, SchemaError
from studies.tradeoffs.time_domain import TD_KEYS, engine_agreement, td_run, time_domain
from studies.tradeoffs.viscous import (den_hartog, pareto_front, plot_landscape, plot_pareto,
                                       plot_sensitivity, sensitivity)

__all__ = ["CONSTRAINTS", "DAMPER_COST", "DEFAULT_BOUNDS", "DEL_KEYS", "FRAME_KEYS", "HYST_NAMES", "KEYS",
           "MOTOR_OBJECTIVE", "OTHER_KEYS", "PENALTY", "PERTURBED", "QUICK_NOTE", "ROBUST_K",
           "ROBUST_SPECTRA", "SMALL_DAMPER", "SPACES", "SPEEDS", "SPREAD", "SYMBOLS", "TABLE1", "TD_KEYS",
           "Evaluator", "Results", "ScenarioSet", "SchemaError", "Space", "baseline_table", "baselines",
           "cma_minimise", "cma_optimum", "config", "damping_ratios", "den_hartog", "describe",
           "engine_agreement", "hysteretic_gap", "main", "offnominal_table", "pareto_front",
           "plot_hysteretic", "plot_landscape", "plot_pareto", "plot_robust", "plot_sensitivity", "report",
           "robust_objective", "robust_optimum", "robust_search_table", "robust_starts", "robust_stats",
           "robust_table", "scenario_set", "sensitivity", "space_table", "spaces", "spectrum_table",
           "spread_of", "table1_row", "td_run", "td_table", "time_domain", "write_outputs"]

if __name__ == "__main__":
    main()
else:
    warnings.warn("studies.suspension_tradeoffs is deprecated: use the package studies.tradeoffs "
                  "(results typed in studies.tradeoffs.schema)", DeprecationWarning, stacklevel=2)

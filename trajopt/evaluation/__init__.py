"""The paper's evaluation (section 5) as one call: ``evaluate(tables=(5, 6, 7, 8, 9))`` runs
the nine planners on the warehouse, the city and the whole delivery (Tables 5-7), the ablation
(Table 8) and the lambda sweep (Table 9) as Dask tasks, adds the composite score F and the
statistics, flies every path of Tables 5 and 6, and writes CSVs, figures and a summary.
Command line: ``python -m trajopt.evaluate`` (or ``trajopt evaluate``)."""

from .evaluate import DEFAULT_OUT, EvaluationResult, TableResult, evaluate, read_table
from .runs import FLIGHT_COLUMNS, PATH_COLUMNS, run_spec
from .tables import ABLATION, ALL_TABLES, LAMBDAS, PAPER_RUNS, RunSpec, specs_for

__all__ = ["evaluate", "EvaluationResult", "TableResult", "read_table", "DEFAULT_OUT", "run_spec", "RunSpec",
           "specs_for", "ABLATION", "LAMBDAS", "ALL_TABLES", "PAPER_RUNS", "PATH_COLUMNS", "FLIGHT_COLUMNS"]

"""Campaigns: sweeps of the coupled impact and BIMPAM over scene keys, ensembles over
pluviation seeds, on Dask; resumable (one file per run), gathered into tables, ensemble
statistics and figures.

    from rockimpact import campaign
    c = campaign.Campaign.from_toml("heights.toml")
    outcome = campaign.execute(c, "results/heights", workers=2)
    gathered, paths = campaign.report(c, "results/heights")

The file's format: :mod:`rockimpact.campaign.spec`; the engine:
:mod:`rockimpact.campaign.engine`; the tables and statistics:
:mod:`rockimpact.campaign.gather`.
"""

from .engine import Outcome, Plan, execute, plan
from .gather import OUTPUTS, Gathered, gather, report
from .histories import histories
from .spec import MODELS, Campaign, Run, run_key
from .statistics import interval

__all__ = ["Campaign", "Gathered", "MODELS", "OUTPUTS", "Outcome", "Plan", "Run", "execute",
           "gather", "histories", "interval", "plan", "report", "run_key"]

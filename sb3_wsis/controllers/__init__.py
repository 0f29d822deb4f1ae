"""Controllers behind one interface: non-learned baselines and adapters for learned policies."""

from sb3_wsis.controllers.base import BaseController, EpisodeContext, GreedyUpper, IdleLower, Level, Team

__all__ = ["BaseController", "EpisodeContext", "GreedyUpper", "IdleLower", "Level", "Team"]

"""One runner and one set of metrics for every controller, learned or not."""

from sb3_wsis.evaluation.metrics import episode_metrics, mean_metrics, records_frame, relative
from sb3_wsis.evaluation.runner import EpisodeResult, TimedController, play_day

__all__ = [
    "EpisodeResult",
    "TimedController",
    "episode_metrics",
    "mean_metrics",
    "play_day",
    "records_frame",
    "relative",
]

"""Pedestrian tracking and prediction: the dynamic obstacle layer (see ``docs/method/tracking.md``).

Person detections become world centroids ([`person_centroids`][zonda.tracking.person_centroids]) and
leave the depth used for
static mapping ([`static_depth_mask`][zonda.tracking.static_depth_mask]). A constant-velocity Kalman
filter runs over all
tracks at once ([`kf_predict`][zonda.tracking.kf_predict], [`kf_update`][zonda.tracking.kf_update]),
detections are matched to tracks by a
gated Hungarian assignment ([`associate`][zonda.tracking.associate]), and
[`PedestrianTracker`][zonda.tracking.PedestrianTracker] holds the tracks.
Predictions ``p(t) = p + v t`` ([`predict_positions`][zonda.tracking.predict_positions]) are
rasterised with a safety
inflation into a dynamic layer ([`rasterize_predictions`][zonda.tracking.rasterize_predictions]) and
a time-indexed stack for MPPI
([`rasterize_prediction_layers`][zonda.tracking.rasterize_prediction_layers]). The ETH/UCY loader
and metrics evaluate predictions on
real trajectories; [`fit_noise_parameters`][zonda.tracking.fit_noise_parameters] fits the filter's
noise to trajectory data by
maximum likelihood.

Examples
--------
>>> from zonda.geometry import GridSpec
>>> tracker = PedestrianTracker()
>>> for k in range(4):
...     tracks = tracker.update([[1.0 + 0.1 * k, 2.0]], timestamp_s=0.2 * k)
>>> grid = GridSpec((0.0, 0.0), 0.1, (40, 40))
>>> times, layers = tracker.obstacle_layers(grid)
>>> times.tolist()
[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
>>> layers.shape, bool(layers[0][20, 13])
((7, 40, 40), True)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.tracking._eth_ucy import (
        PedestrianTrajectories,
        constant_velocity_forecast,
        displacement_errors,
        future_at,
        load_eth_ucy,
        trajectory_windows,
    )
    from zonda.tracking._fit import (
        NoiseFit,
        PredictionFit,
        fit_noise_parameters,
        fit_prediction_noise,
        innovation_log_likelihood,
    )
    from zonda.tracking._kalman import (
        filter_sequences,
        kf_init,
        kf_predict,
        kf_update,
        process_noise,
        transition_matrix,
    )
    from zonda.tracking._monitor import (
        PeopleMonitor,
        PeopleUpdate,
        StepAside,
        Threat,
        YieldSwath,
        segment_distance,
    )
    from zonda.tracking._perception import PersonCentroids, person_centroids, static_depth_mask
    from zonda.tracking._raster import rasterize_prediction_layers, rasterize_predictions
    from zonda.tracking._tracker import (
        Association,
        PedestrianTracker,
        Track,
        associate,
        current_positions,
        predict_positions,
    )

__all__ = [
    "Association",
    "NoiseFit",
    "PedestrianTracker",
    "PedestrianTrajectories",
    "PeopleMonitor",
    "PeopleUpdate",
    "PersonCentroids",
    "PredictionFit",
    "StepAside",
    "Threat",
    "Track",
    "YieldSwath",
    "associate",
    "constant_velocity_forecast",
    "current_positions",
    "displacement_errors",
    "filter_sequences",
    "fit_noise_parameters",
    "fit_prediction_noise",
    "future_at",
    "innovation_log_likelihood",
    "kf_init",
    "kf_predict",
    "kf_update",
    "load_eth_ucy",
    "person_centroids",
    "predict_positions",
    "process_noise",
    "rasterize_prediction_layers",
    "rasterize_predictions",
    "segment_distance",
    "static_depth_mask",
    "trajectory_windows",
    "transition_matrix",
]

# Where each name lives: the module is imported on first access (see zonda._lazy).
_WHERE: dict[str, str] = {
    "segment_distance": "zonda.tracking._monitor",
    "YieldSwath": "zonda.tracking._monitor",
    "Threat": "zonda.tracking._monitor",
    "StepAside": "zonda.tracking._monitor",
    "PeopleUpdate": "zonda.tracking._monitor",
    "PeopleMonitor": "zonda.tracking._monitor",
    "Association": "zonda.tracking._tracker",
    "NoiseFit": "zonda.tracking._fit",
    "PredictionFit": "zonda.tracking._fit",
    "PedestrianTracker": "zonda.tracking._tracker",
    "PedestrianTrajectories": "zonda.tracking._eth_ucy",
    "PersonCentroids": "zonda.tracking._perception",
    "Track": "zonda.tracking._tracker",
    "associate": "zonda.tracking._tracker",
    "constant_velocity_forecast": "zonda.tracking._eth_ucy",
    "current_positions": "zonda.tracking._tracker",
    "displacement_errors": "zonda.tracking._eth_ucy",
    "filter_sequences": "zonda.tracking._kalman",
    "fit_noise_parameters": "zonda.tracking._fit",
    "fit_prediction_noise": "zonda.tracking._fit",
    "future_at": "zonda.tracking._eth_ucy",
    "innovation_log_likelihood": "zonda.tracking._fit",
    "kf_init": "zonda.tracking._kalman",
    "kf_predict": "zonda.tracking._kalman",
    "kf_update": "zonda.tracking._kalman",
    "load_eth_ucy": "zonda.tracking._eth_ucy",
    "person_centroids": "zonda.tracking._perception",
    "predict_positions": "zonda.tracking._tracker",
    "process_noise": "zonda.tracking._kalman",
    "rasterize_prediction_layers": "zonda.tracking._raster",
    "rasterize_predictions": "zonda.tracking._raster",
    "static_depth_mask": "zonda.tracking._perception",
    "trajectory_windows": "zonda.tracking._eth_ucy",
    "transition_matrix": "zonda.tracking._kalman",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())

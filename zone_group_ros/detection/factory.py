"""Detector backends by name: ``make_detector(name, **params)`` and the parameters each backend takes."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

from zone_group_ros.detection.base import (
    BACKENDS,
    DEFAULT_BACKEND,
    DEFAULT_SCORE_THRESHOLDS,
    Detector,
)
from zone_group_ros.detection.fasterrcnn import FasterRCNNDetector
from zone_group_ros.detection.hog import HOGDetector
from zone_group_ros.detection.onnx_yolo import OnnxYoloDetector
from zone_group_ros.detection.ssdlite import SSDLiteDetector
from zone_group_ros.detection.zone_aware import ZoneHOGDetector
from zone_group_ros.errors import ConfigError

# ---------------------------------------------------------------------------------------------------------------
# Factory

_FACTORIES: Final[dict[str, Callable[..., Detector]]] = {
    'fasterrcnn': FasterRCNNDetector,
    'hog': HOGDetector,
    'onnx': OnnxYoloDetector,
    'ssdlite': SSDLiteDetector,
    'zone_hog': ZoneHOGDetector,
}


#: The backend parameters that name a model file (checked to be a file, not a directory, before a backend loads).
MODEL_FILE_PARAMETERS: Final[tuple[str, ...]] = ('weights_path', 'model_path')


def backend_parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters a backend accepts."""
    if name not in _FACTORIES:
        raise ConfigError(f"unknown detector backend '{name}' (known: {', '.join(BACKENDS)})")
    return tuple(inspect.signature(_FACTORIES[name]).parameters)


def make_detector(name: str = DEFAULT_BACKEND, **params: Any) -> Detector:
    """Build a detector backend by name.

    Parameters
    ----------
    name
        One of :data:`BACKENDS`.
    **params
        The backend's keyword parameters (see each class); ``score_threshold=None`` means the backend's default.

    Raises
    ------
    ConfigError
        On an unknown backend, a parameter the backend does not take, an invalid value, or a model file parameter
        that names a directory.
    DetectorError
        When the backend cannot be built (missing or unusable model file, torch or an execution provider not
        installed, bad weights).
    """
    accepted = backend_parameters(name)
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ConfigError(f"detector backend '{name}' does not take {', '.join(unknown)} "
                          f"(it takes: {', '.join(accepted)})")
    if params.get('score_threshold', 0.0) is None:
        params['score_threshold'] = DEFAULT_SCORE_THRESHOLDS[name]
    for key in MODEL_FILE_PARAMETERS:
        path = Path(str(params.get(key) or ''))
        if str(path) not in ('', '.', 'none') and path.exists() and not path.is_file():
            raise ConfigError(f'{key} {path} exists but is not a file (a directory?): give the model file itself')
    return _FACTORIES[name](**params)

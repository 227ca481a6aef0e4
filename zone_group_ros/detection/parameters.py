"""The detector's parameters (the detector node's): one spec, the single source of their defaults, descriptions,
ranges and checks (:mod:`zone_group_ros.settings.spec`), and which backend takes which of them, under what keyword
(:func:`detector_arguments`): the node neither re-lists the backends' keyword arguments nor sets attributes on
a built detector (it calls :meth:`~zone_group_ros.detection.base.Detector.configure`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

from zone_group_ros.detection.base import BACKENDS, DEFAULT_BACKEND, DEFAULT_SCORE_THRESHOLDS, LIVE_SETTINGS
from zone_group_ros.detection.onnx_yolo import LAYOUTS, MAX_INPUT_SIZE, parse_device
from zone_group_ros.errors import ConfigError
from zone_group_ros.settings.spec import Check, ParamSpec, ParamTable

#: Largest hog_upscale: 4 already turns a 1080p image into 7680x4320 (100 MB for HOG to scan).
MAX_HOG_UPSCALE = 4.0
#: Parameters every backend takes (same keyword).
COMMON_ARGUMENTS: Final[tuple[str, ...]] = ('score_threshold', 'classes', 'max_detections')
#: backend -> {parameter: the backend's keyword argument} beyond COMMON_ARGUMENTS.
BACKEND_ARGUMENTS: Final[dict[str, dict[str, str]]] = {
    'fasterrcnn': {'weights_path': 'weights_path', 'device': 'device', 'fasterrcnn_min_size': 'min_size'},
    'hog': {'hog_scale': 'scale', 'hog_upscale': 'upscale'},
    'onnx': {'weights_path': 'weights_path', 'device': 'device', 'layout': 'layout', 'input_size': 'input_size',
             'class_names': 'class_names', 'nms_iou': 'nms_iou', 'num_threads': 'num_threads'},
    'ssdlite': {'model_path': 'model_path', 'tiling': 'tiling', 'tile_grid': 'tile_grid',
                'tile_overlap': 'tile_overlap', 'num_threads': 'num_threads'},
    'zone_hog': {'hog_scale': 'scale', 'zone_far_line': 'far_line', 'zone_work_width': 'work_width',
                 'zone_near_above': 'near_above', 'zone_band': 'band', 'zone_band_upscale': 'band_upscale',
                 'zone_small_band': 'small_band', 'zone_small_upscale': 'small_upscale',
                 'zone_small_offset': 'small_offset'},
}


def _device_ok(v: Mapping[str, Any]) -> str | None:
    try:
        parse_device(v['device'])  # fasterrcnn refuses tensorrt itself
    except ConfigError as exc:
        return str(exc)
    return None


def _class_names_ok(v: Mapping[str, Any]) -> str | None:
    if all(v['class_names']):
        return None
    return f"class_names must be non-empty names, got {list(v['class_names'])}"


def _band_ok(name: str, v: Mapping[str, Any]) -> str | None:
    above, below = v[name]
    if above + below > 0:
        return None
    return f'{name} must span some rows (above + below > 0), got {list(v[name])}'


_THRESHOLDS = ', '.join(f'{k} {v}' for k, v in DEFAULT_SCORE_THRESHOLDS.items())

#: The detector's parameters (the backend's ``choices`` are the detector backends; the node adds its own two).
DETECTOR_PARAMETERS = ParamTable((
    ParamSpec('backend', DEFAULT_BACKEND, f"detector: {', '.join(BACKENDS)}; read at start-up", choices=BACKENDS,
              read_only=True),
    ParamSpec('score_threshold', -1.0, f'least detection score, unbounded (finite); negative: the backend\'s '
              f'default ({_THRESHOLDS}; recorded: keep every pedestrian)'),
    ParamSpec('max_detections', 1000, 'most pedestrians per keyframe (the highest scores are kept), >= 1; the '
              'default does not cut a crowd (zone-group synth --crowd 1000; MOT17-04 has ~50 a frame): a cut '
              'crowd loses its lowest-scored people before grouping sees them', minimum=1),
    ParamSpec('classes', ('person',), 'class names kept (COCO names for fasterrcnn; onnx: the model\'s, see '
              'class_names); [\'*\'] keeps every class', kind='string_array'),
    ParamSpec('tiling', False, 'ssdlite: also detect on overlapping tiles and merge with NMS (finds smaller '
              'people, ~5x time)'),
    ParamSpec('tile_grid', (2, 2), 'ssdlite tiling: columns, rows, each >= 1; read at start-up', minimum=1,
              length=2, read_only=True),
    ParamSpec('tile_overlap', 0.25, 'ssdlite tiling: overlap of neighbouring tiles, in [0, 1); read at start-up',
              minimum=0.0, maximum=1.0, exclusive_maximum=True, read_only=True),
    ParamSpec('model_path', '', 'ssdlite: ONNX model file; empty: the model shipped with the package; read at '
              'start-up', read_only=True),
    ParamSpec('weights_path', '', 'fasterrcnn: state-dict file; empty: torchvision\'s COCO weights (downloaded '
              'once, needs network); none: untrained. onnx: the exported .onnx model (required); read at start-up',
              read_only=True),
    ParamSpec('device', 'cpu', 'fasterrcnn: cpu, cuda or cuda:<index>; onnx: cpu, cuda[:<index>] or '
              'tensorrt[:<index>] (onnxruntime-gpu); read at start-up', read_only=True),
    ParamSpec('layout', 'auto', f"onnx: output layout, {', '.join(LAYOUTS)} (auto: [1, 4+C, N] is yolov8, "
              '[1, N, 6] end2end); read at start-up', choices=LAYOUTS, read_only=True),
    ParamSpec('input_size', 0, 'onnx: input side for a model with dynamic height and width, pixels, a multiple of '
              f'32, in [0, {MAX_INPUT_SIZE}]; 0: the model\'s fixed size, or 640 when dynamic; read at start-up',
              minimum=0, maximum=MAX_INPUT_SIZE, read_only=True),
    ParamSpec('class_names', (), 'onnx: names of the model\'s classes by id; empty: the model\'s names metadata, '
              'else COCO\'s 80; read at start-up', kind='string_array', read_only=True),
    ParamSpec('nms_iou', 0.7, 'onnx (yolov8 layout): IoU above which the lower-scored box of a class is '
              'suppressed, in (0, 1]', minimum=0.0, exclusive_minimum=True, maximum=1.0),
    ParamSpec('fasterrcnn_min_size', 800, 'fasterrcnn: shorter image side after its internal resize, pixels, >= 1; '
              'read at start-up', minimum=1, read_only=True),
    ParamSpec('hog_scale', 1.05, 'hog: image pyramid step, > 1 (1.2 is ~3x faster and misses more); read at '
              'start-up', minimum=1.0, exclusive_minimum=True, read_only=True),
    ParamSpec('hog_upscale', 1.0, 'hog: resize the image by this factor first (2 finds people under 100 px), in '
              '(0, 4]; read at start-up', minimum=0.0, exclusive_minimum=True, maximum=MAX_HOG_UPSCALE,
              read_only=True),
    ParamSpec('zone_far_line', 0.5, 'zone_hog: the far filter\'s line, a fraction of the image height (the '
              'grouping\'s horizon_ratio), where the bands are placed; nothing above the topmost band is looked at, '
              'in [0, 1); read at start-up',
              minimum=0.0, maximum=1.0, exclusive_maximum=True, read_only=True),
    ParamSpec('zone_work_width', 960, 'zone_hog: frames wider than this are resized to it first, pixels, >= 0 '
              '(0: never); read at start-up', minimum=0, read_only=True),
    ParamSpec('zone_near_above', 0.5, 'zone_hog: the near pass (scale 1) starts this fraction of the image height '
              'above the far line (0.5: the top; near people reach far above the line, MOT17: to 0.35 x height), '
              'in [0, 1]; read at start-up', minimum=0.0, maximum=1.0, read_only=True),
    ParamSpec('zone_band', (0.04, 0.12), 'zone_hog: the far band, fractions of the image height above and below '
              'the far line (above + below > 0), each in [-1, 1]; read at start-up', minimum=-1.0, maximum=1.0,
              length=2, read_only=True),
    ParamSpec('zone_band_upscale', 2.0, 'zone_hog: the far band is resized by this factor (2 finds people of '
              '~48 px), in (0, 4]; read at start-up', minimum=0.0, exclusive_minimum=True, maximum=MAX_HOG_UPSCALE,
              read_only=True),
    ParamSpec('zone_small_band', (0.03, 0.08), 'zone_hog: the Daimler 48x96 pass\'s band, fractions of the image '
              'height above and below the far line (above + below > 0), each in [-1, 1]; read at start-up',
              minimum=-1.0, maximum=1.0, length=2, read_only=True),
    ParamSpec('zone_small_upscale', 2.0, 'zone_hog: the Daimler band is resized by this factor (2 finds people of '
              '~36 px), in [0, 4], 0: no Daimler pass; read at start-up', minimum=0.0, maximum=MAX_HOG_UPSCALE,
              read_only=True),
    ParamSpec('zone_small_offset', 1.0, 'zone_hog: subtracted from the Daimler pass\'s SVM margins before the '
              'merge and the score threshold, unbounded (finite); read at start-up', read_only=True),
    ParamSpec('num_threads', 1, 'ssdlite and onnx (on CPU): onnxruntime threads, >= 0, 0: one per core; 1 leaves a '
              'core to the tracker and is as fast for the small ssdlite model; read at start-up (fasterrcnn uses '
              'torch\'s default)', minimum=0, read_only=True),
), (
    Check('device', ('device',), _device_ok),
    Check('class_names', ('class_names',), _class_names_ok),
    Check('zone_band', ('zone_band',), lambda v: _band_ok('zone_band', v)),
    Check('zone_small_band', ('zone_small_band',), lambda v: _band_ok('zone_small_band', v)),
))


def classes_filter(classes: list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """The ``classes`` parameter as a detector class filter: ``[]`` or ``['*']`` keep every class."""
    names = tuple(str(c) for c in classes)
    return () if names in ((), ('*',)) else names


def _argument(name: str, value: Any) -> Any:
    """A parameter value in the form the backends take."""
    if name == 'score_threshold':
        return None if value < 0 else float(value)  # None: the backend's default
    if name == 'classes':
        return classes_filter(value)
    if name in ('tile_grid', 'class_names', 'zone_band', 'zone_small_band'):
        return tuple(value)
    return value


def detector_arguments(backend: str, values: Mapping[str, Any], *, live: bool = False) -> dict[str, Any]:
    """The keyword arguments of ``make_detector(backend, ...)`` from validated parameter values, or with
    ``live`` those of the built detector's :meth:`~zone_group_ros.detection.base.Detector.configure`.

    Raises
    ------
    ConfigError
        On a backend that is not a detector backend.
    """
    if backend not in BACKEND_ARGUMENTS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    names = {n: n for n in COMMON_ARGUMENTS} | BACKEND_ARGUMENTS[backend]
    if live:
        names = {n: k for n, k in names.items() if k in LIVE_SETTINGS[backend]}
    out = {keyword: _argument(name, values[name]) for name, keyword in names.items()}
    if backend == 'fasterrcnn' and not live:
        out['max_size'] = max(1333, int(out['min_size']))  # torchvision's default longer side, or the shorter
    return out

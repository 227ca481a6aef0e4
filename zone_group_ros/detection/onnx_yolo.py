"""The ``onnx`` backend: a user's YOLO model exported to ONNX (Ultralytics ``yolo export format=onnx``).

Two output layouts are understood, as Ultralytics exports them:

- ``yolov8``: ``[1, 4 + C, N]`` (YOLOv8, YOLO11 and the other anchor-free heads): per candidate the box centre and
  size (cx, cy, w, h) and C class scores, all in input pixels; needs non-maximum suppression.
- ``end2end``: ``[1, N, 6]`` (YOLOv10, YOLO26 and ``end2end`` exports): x1, y1, x2, y2, score, class id, in input
  pixels, already suppressed.

Preprocessing is Ultralytics' own for these models (``LetterBox(auto=False, center=True)`` then
``/ 255``): the image is resized keeping its aspect ratio to fit the model's input (bilinear), padded to it with
grey 114 on both sides (the odd pixel goes to the bottom / right side), turned to RGB, scaled to 0-1, and fed
as NCHW float32 (float16 for a half-precision export). Boxes are mapped back through the same letterbox
(Ultralytics' ``scale_boxes``). Post-processing follows Ultralytics' ``non_max_suppression``: the best class per
candidate, the class and score filter, at most 30000 candidates into class-aware NMS. OpenCV's
``cv2.dnn.NMSBoxesBatched`` does the NMS (greedy, per class).

Class names come from the ``class_names`` parameter, else the ``names`` metadata that Ultralytics writes into the
ONNX file, else COCO's 80 names when the model has 80 classes, else ``class_<id>``.

Execution providers (``device``): ``cpu`` (default), ``cuda[:N]`` (onnxruntime's CUDAExecutionProvider),
``tensorrt[:N]`` (TensorrtExecutionProvider, falling back to CUDA then CPU for the nodes it does not take). Both
need an onnxruntime build that has them (``onnxruntime-gpu``); without it the backend says which one is missing.
"""

from __future__ import annotations

import ast
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import (
    DEFAULT_SCORE_THRESHOLDS,
    Configurable,
    FloatArray,
    check_common,
    check_image,
    check_iou,
    to_pedestrians,
)
from zone_group_ros.errors import ConfigError, DetectorError
from zone_group_ros.types import Pedestrian

LAYOUTS: Final[tuple[str, ...]] = ('auto', 'yolov8', 'end2end')
#: Input side used for a model whose height and width are dynamic and no ``input_size`` is given.
DEFAULT_DYNAMIC_SIZE: Final[int] = 640
#: Ultralytics' letterbox padding value.
PAD_VALUE: Final[int] = 114
#: Candidates given to NMS at most (Ultralytics' ``max_nms``).
MAX_NMS: Final[int] = 30000
#: Largest stride of the YOLO heads: a dynamic model's input side must be a multiple of it.
DEFAULT_STRIDE: Final[int] = 32
#: Largest input side (pixels): 4096 x 4096 x 3 float32 is a 200 MB blob, far more than any exported YOLO model
#: is trained for (640, 1280); beyond it a typo (65536) would be a memory error instead of a clear refusal.
MAX_INPUT_SIZE: Final[int] = 4096
#: Largest metadata ``stride`` accepted (YOLO heads use 8..64).
MAX_STRIDE: Final[int] = 1024
#: The 80 COCO class names in the order of Ultralytics' ``coco.yaml`` (class id = index). Written out rather than
#: taken from torchvision's 91-entry list because torch is an optional dependency.
COCO80: Final[tuple[str, ...]] = (
    'person', 'bicycle', 'car', 'motorcycle', 'airplane', 'bus', 'train', 'truck', 'boat', 'traffic light',
    'fire hydrant', 'stop sign', 'parking meter', 'bench', 'bird', 'cat', 'dog', 'horse', 'sheep', 'cow',
    'elephant', 'bear', 'zebra', 'giraffe', 'backpack', 'umbrella', 'handbag', 'tie', 'suitcase', 'frisbee',
    'skis', 'snowboard', 'sports ball', 'kite', 'baseball bat', 'baseball glove', 'skateboard', 'surfboard',
    'tennis racket', 'bottle', 'wine glass', 'cup', 'fork', 'knife', 'spoon', 'bowl', 'banana', 'apple',
    'sandwich', 'orange', 'broccoli', 'carrot', 'hot dog', 'pizza', 'donut', 'cake', 'chair', 'couch',
    'potted plant', 'bed', 'dining table', 'toilet', 'tv', 'laptop', 'mouse', 'remote', 'keyboard', 'cell phone',
    'microwave', 'oven', 'toaster', 'sink', 'refrigerator', 'book', 'clock', 'vase', 'scissors', 'teddy bear',
    'hair drier', 'toothbrush')
_PROVIDERS: Final[dict[str, str]] = {'cuda': 'CUDAExecutionProvider', 'tensorrt': 'TensorrtExecutionProvider'}


def parse_device(device: str) -> tuple[str, int]:
    """``cpu``, ``cuda[:N]`` or ``tensorrt[:N]`` as (kind, device index).

    Raises
    ------
    ConfigError
        For anything else.
    """
    kind, _, index = str(device).partition(':')
    if (kind == 'cpu' and not index) or (kind in _PROVIDERS and (not index or index.isdigit())):
        return kind, int(index or 0)
    raise ConfigError(f"device must be cpu, cuda, cuda:<index>, tensorrt or tensorrt:<index>, got '{device}'")


def execution_providers(device: str) -> list[Any]:
    """onnxruntime providers (with options) for a device, checked against the installed onnxruntime.

    Raises
    ------
    ConfigError
        On an unknown device.
    DetectorError
        When the installed onnxruntime lacks the provider the device needs.
    """
    import onnxruntime as ort

    kind, index = parse_device(device)
    if kind == 'cpu':
        return ['CPUExecutionProvider']
    available = ort.get_available_providers()
    needed = [_PROVIDERS[kind]] + (['CUDAExecutionProvider'] if kind == 'tensorrt' else [])
    missing = [p for p in needed if p not in available]
    if missing:
        raise DetectorError(
            f"device '{device}' needs onnxruntime's {' and '.join(missing)}, which the installed onnxruntime "
            f"{ort.__version__} does not have (it has {', '.join(available)}): pip uninstall onnxruntime && "
            f"pip install onnxruntime-gpu=={ort.__version__} (and the CUDA / cuDNN / TensorRT libraries its "
            f"execution-provider pages name for that version)")
    cuda = ('CUDAExecutionProvider', {'device_id': index})
    if kind == 'cuda':
        return [cuda, 'CPUExecutionProvider']
    cache = Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache')) / 'zone_group_ros' / 'tensorrt'
    trt = ('TensorrtExecutionProvider', {'device_id': index, 'trt_engine_cache_enable': True,
                                         'trt_engine_cache_path': str(cache)})
    return [trt, cuda, 'CPUExecutionProvider']


def letterbox_geometry(width: int, height: int, in_w: int, in_h: int) -> tuple[float, int, int, int, int]:
    """Ultralytics' letterbox of a width x height image into in_w x in_h: (gain, resized w, resized h, left, top).

    The gain is ``min(in_h / height, in_w / width)``; the resized size is rounded; the padding is split with
    ``round(pad / 2 - 0.1)`` before (left / top) and the rest after.
    """
    gain = min(in_h / height, in_w / width)
    new_w, new_h = int(round(width * gain)), int(round(height * gain))
    left = int(round((in_w - new_w) / 2 - 0.1))
    top = int(round((in_h - new_h) / 2 - 0.1))
    return gain, new_w, new_h, left, top


def letterbox(bgr: NDArray[np.uint8], in_w: int, in_h: int) -> tuple[NDArray[np.uint8], float, int, int]:
    """Resize keeping the aspect ratio and pad with grey 114 to in_w x in_h; returns (image, gain, left, top)."""
    height, width = bgr.shape[:2]
    gain, new_w, new_h, left, top = letterbox_geometry(width, height, in_w, in_h)
    resized = bgr if (new_w, new_h) == (width, height) else cv2.resize(bgr, (new_w, new_h),
                                                                        interpolation=cv2.INTER_LINEAR)
    padded = cv2.copyMakeBorder(resized, top, in_h - new_h - top, left, in_w - new_w - left, cv2.BORDER_CONSTANT,
                                value=(PAD_VALUE, PAD_VALUE, PAD_VALUE))
    return padded.astype(np.uint8, copy=False), gain, left, top  # uint8 in, uint8 out (astype copies nothing)


def metadata_names(meta: dict[str, str], source: str) -> tuple[str, ...] | None:
    """Class names from Ultralytics' ``names`` metadata (``"{0: 'person', 1: 'bicycle'}"``), None if absent.

    Raises
    ------
    DetectorError
        When the entry is there but is not a dict of consecutive class ids from 0 (or a list) of names.
    """
    text = meta.get('names')
    if text is None:
        return None
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as exc:  # '[' * 10000: recursion
        raise DetectorError(f"{source}: metadata 'names' is not a Python literal: {text[:80]!r}") from exc
    if isinstance(value, (list, tuple)):
        value = dict(enumerate(value))
    if not isinstance(value, dict) or not all(type(k) is int and isinstance(v, str) for k, v in value.items()) \
            or sorted(value) != list(range(len(value))):
        raise DetectorError(f"{source}: metadata 'names' must map class ids 0..C-1 to names, got {text[:80]!r}")
    return tuple(str(value[i]) for i in range(len(value)))


def metadata_stride(meta: dict[str, str], source: str) -> int:
    """The model's largest stride from Ultralytics' ``stride`` metadata (``'32'``); DEFAULT_STRIDE when absent.

    Raises
    ------
    DetectorError
        When the entry is there but is not an integer in [1, MAX_STRIDE].
    """
    text = meta.get('stride')
    if text is None:
        return DEFAULT_STRIDE
    value = text.strip()
    if not re.fullmatch(r'[0-9]{1,5}', value) or not 1 <= int(value) <= MAX_STRIDE:  # '-1', '1e9', '8.5', '¹'
        raise DetectorError(f"{source}: metadata 'stride' must be an integer in [1, {MAX_STRIDE}], got "
                            f'{text[:40]!r}')
    return int(value)


class OnnxYoloDetector(Configurable):
    """A YOLO model exported to ONNX (YOLOv8 / YOLO11 ``[1, 4+C, N]`` or end-to-end ``[1, N, 6]`` output).

    Parameters
    ----------
    weights_path
        The ``.onnx`` file (required).
    device
        ``cpu``, ``cuda[:N]`` or ``tensorrt[:N]`` (see :func:`execution_providers`).
    layout
        ``auto`` (from the output shape), ``yolov8`` or ``end2end``.
    input_size
        Input side (square) for a model with dynamic height and width, a multiple of 32 (0: 640). A model with a
        fixed input uses its own size; a different non-zero ``input_size`` is refused.
    score_threshold, classes, max_detections
        Output filter; ``classes`` are class names (empty: every class), ``person`` is COCO class 0.
    class_names
        Names of the model's classes by id; empty: the model's ``names`` metadata, else COCO's when it has 80.
    nms_iou
        IoU above which the lower-scored box of a class is suppressed (``yolov8`` layout; Ultralytics' default 0.7).
    num_threads
        onnxruntime intra-op threads on CPU; 0: one per core. Idle threads do not spin.

    Raises
    ------
    ConfigError
        On an invalid parameter, a ``class_names`` list that does not fit the model, class names in ``classes``
        that the model does not have, or an ``input_size`` the model does not accept.
    DetectorError
        When the file is missing or not an ONNX model, the model's input is not an image tensor, its output is in
        neither layout, or the device's execution provider is not installed.
    """

    name = 'onnx'

    def __init__(self, *, weights_path: str | Path = '', device: str = 'cpu', layout: str = 'auto',
                 input_size: int = 0, score_threshold: float = DEFAULT_SCORE_THRESHOLDS['onnx'],
                 classes: Sequence[str] = ('person',), class_names: Sequence[str] = (), max_detections: int = 100,
                 nms_iou: float = 0.7, num_threads: int = 0) -> None:
        self.classes = check_common(score_threshold, classes, max_detections)
        check_iou('nms_iou', nms_iou)
        if layout not in LAYOUTS:
            raise ConfigError(f"layout must be one of {', '.join(LAYOUTS)}, got '{layout}'")
        if isinstance(input_size, bool) or not isinstance(input_size, int) or not 0 <= input_size <= MAX_INPUT_SIZE:
            raise ConfigError(f'input_size must be an integer in [0, {MAX_INPUT_SIZE}], got {input_size!r}')
        if num_threads < 0:
            raise ConfigError(f'num_threads must be >= 0, got {num_threads}')
        if isinstance(class_names, str):
            raise ConfigError(f"class_names must be a list of names, got the string '{class_names}'")
        providers = execution_providers(device)
        if not str(weights_path):
            raise ConfigError('the onnx backend needs weights_path: the exported .onnx model file')
        self.model_path = Path(weights_path)
        if not self.model_path.is_file():
            what = 'exists but is not a file (a directory?)' if self.model_path.exists() else 'does not exist'
            raise DetectorError(f'ONNX model file {self.model_path} {what}')
        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.nms_iou = float(nms_iou)
        self.device = device
        self._session = self._open(providers, num_threads)
        meta = dict(self._session.get_modelmeta().custom_metadata_map)
        if meta.get('task', 'detect') != 'detect':
            raise DetectorError(f"{self.model_path} is a '{meta['task']}' model; the onnx backend runs detection "
                                f"models (task 'detect')")
        self.input_w, self.input_h, self._dtype = self._input_geometry(input_size, meta)
        self.layout, self.num_classes = self._probe(layout)
        self.class_names = self._names(tuple(str(c) for c in class_names), meta)
        unknown = [c for c in self.classes if c not in self.class_names]
        if unknown:
            shown = ', '.join(self.class_names[:12]) + (', ...' if len(self.class_names) > 12 else '')
            raise ConfigError(f"classes {', '.join(unknown)} are not classes of {self.model_path.name} "
                              f"(its {len(self.class_names)} classes: {shown})")

    # ------------------------------------------------------------------ loading

    def _open(self, providers: list[Any], num_threads: int) -> Any:
        import onnxruntime as ort

        options = ort.SessionOptions()
        if num_threads:
            options.intra_op_num_threads = num_threads
        options.add_session_config_entry('session.intra_op.allow_spinning', '0')
        options.log_severity_level = 3  # onnxruntime's own warnings would repeat what the errors below say
        try:
            session = ort.InferenceSession(str(self.model_path), sess_options=options, providers=providers)
        except Exception as exc:  # onnxruntime raises its own untyped errors on a bad file
            detail = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
            raise DetectorError(f'cannot load {self.model_path} as an ONNX model: {detail}') from exc
        wanted = providers[0][0] if isinstance(providers[0], tuple) else providers[0]
        if wanted not in session.get_providers():  # onnxruntime falls back to CPU when CUDA libraries fail to load
            raise DetectorError(f'onnxruntime could not start {wanted} for {self.model_path} (CUDA, cuDNN or '
                                f'TensorRT libraries missing or mismatched?); it runs on {session.get_providers()}')
        if len(session.get_inputs()) != 1:
            raise DetectorError(f'{self.model_path} has {len(session.get_inputs())} inputs; an exported YOLO '
                                f'model has one (images, 1x3xHxW)')
        return session

    def _input_geometry(self, input_size: int, meta: dict[str, str]) -> tuple[int, int, type]:
        inp = self._session.get_inputs()[0]
        shape = list(inp.shape)
        if inp.type not in ('tensor(float)', 'tensor(float16)'):
            raise DetectorError(f'{self.model_path}: input {inp.name} is {inp.type}; expected float32 or float16 '
                                f'(an exported YOLO model takes 1x3xHxW floats in 0-1)')
        if len(shape) != 4 or shape[1] != 3 or (isinstance(shape[0], int) and shape[0] != 1):
            raise DetectorError(f'{self.model_path}: input {inp.name} has shape {shape}; expected [1, 3, H, W]')
        dtype = np.float16 if inp.type == 'tensor(float16)' else np.float32
        fixed_h, fixed_w = (d if isinstance(d, int) and d > 0 else None for d in shape[2:])
        if max(fixed_h or 0, fixed_w or 0) > MAX_INPUT_SIZE:
            raise DetectorError(f'{self.model_path}: input shape {shape} is larger than {MAX_INPUT_SIZE} pixels a '
                                f'side')
        if fixed_h is not None and fixed_w is not None:
            if input_size and (input_size, input_size) != (fixed_w, fixed_h):
                raise ConfigError(f'{self.model_path.name} takes a fixed {fixed_w}x{fixed_h} input; input_size '
                                  f'{input_size} is not accepted (set input_size to 0, or export with dynamic=True)')
            return fixed_w, fixed_h, dtype
        if fixed_h is not None or fixed_w is not None:
            raise DetectorError(f'{self.model_path}: input shape {shape} has one fixed and one dynamic side; '
                                f'export with both fixed or both dynamic')
        size = input_size or DEFAULT_DYNAMIC_SIZE
        stride = metadata_stride(meta, self.model_path.name)
        if size % stride:
            raise ConfigError(f'input_size {size} is not accepted by {self.model_path.name}: it must be a multiple '
                              f'of the model stride {stride} (e.g. {max(stride, round(size / stride) * stride)})')
        return size, size, dtype

    def _run(self, blob: NDArray[Any]) -> NDArray[np.float32]:
        from onnxruntime.capi.onnxruntime_pybind11_state import Fail, InvalidArgument, RuntimeException

        inp = self._session.get_inputs()[0].name
        try:
            outputs = self._session.run(None, {inp: blob})
        except (Fail, InvalidArgument, RuntimeException) as exc:
            detail = str(exc).strip().splitlines()[-1]
            raise DetectorError(f'{self.model_path.name} failed on a {blob.shape[3]}x{blob.shape[2]} input: '
                                f'{detail}') from exc
        return np.asarray(outputs[0])

    def _probe(self, layout: str) -> tuple[str, int]:
        """Run the model once on a grey input: checks that it accepts the input size, finds the layout."""
        blob: NDArray[Any] = np.full((1, 3, self.input_h, self.input_w), PAD_VALUE / 255.0, dtype=self._dtype)
        try:
            out = self._run(blob)
        except DetectorError as exc:
            raise ConfigError(f'{self.model_path.name} does not accept a {self.input_w}x{self.input_h} input '
                              f'({exc})') from exc
        shape = list(out.shape)
        expected = ('expected [1, 4 + classes, N] (YOLOv8 / YOLO11, layout yolov8) or [1, N, 6] (YOLOv10 / YOLO26 '
                    'end-to-end, layout end2end)')
        if len(shape) != 3 or shape[0] != 1:
            raise DetectorError(f'{self.model_path.name}: output shape {shape} is not a detection output; {expected}')
        if layout == 'auto':
            if shape[2] == 6 and shape[1] != 6:
                layout = 'end2end'
            elif 5 <= shape[1] < shape[2]:
                layout = 'yolov8'
            else:
                raise DetectorError(f'{self.model_path.name}: cannot tell the layout of output shape {shape}; '
                                    f'{expected} (set layout)')
        if layout == 'end2end' and shape[2] != 6:
            raise DetectorError(f'{self.model_path.name}: output shape {shape} is not end2end [1, N, 6]')
        if layout == 'yolov8' and shape[1] < 5:
            raise DetectorError(f'{self.model_path.name}: output shape {shape} is not yolov8 [1, 4 + classes, N]')
        return layout, (shape[1] - 4 if layout == 'yolov8' else 0)

    def _names(self, given: tuple[str, ...], meta: dict[str, str]) -> tuple[str, ...]:
        count = self.num_classes  # 0 for end2end: the output does not say how many classes there are
        from_meta = metadata_names(meta, self.model_path.name)
        if given:
            if count and len(given) != count:
                raise ConfigError(f'class_names has {len(given)} names; {self.model_path.name} has {count} classes')
            return given
        if from_meta is not None:
            if count and len(from_meta) != count:
                raise DetectorError(f"{self.model_path.name}: metadata 'names' has {len(from_meta)} names, the "
                                    f'output {count} classes')
            return from_meta
        if count in (0, len(COCO80)):
            return COCO80
        return tuple(f'class_{i}' for i in range(count))

    # ------------------------------------------------------------------ detection

    def _class_name(self, class_id: int) -> str:
        return self.class_names[class_id] if 0 <= class_id < len(self.class_names) else f'class_{class_id}'

    def _candidates(self, out: NDArray[np.float32]) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
        """Boxes (x1, y1, x2, y2, input pixels), scores and class ids that pass the score and class filter."""
        allowed = None if not self.classes else [i for i, n in enumerate(self.class_names) if n in self.classes]
        if self.layout == 'end2end':
            rows = out[0].astype(np.float64)
            raw_ids = rows[:, 5]
            good_id = np.isfinite(raw_ids) & (raw_ids > -0.5) & (raw_ids < len(self.class_names) - 0.5)
            rows = rows[good_id]  # a class id NaN, huge or negative is no class: the row is dropped
            boxes, scores, ids = rows[:, :4], rows[:, 4], rows[:, 5].round().astype(np.int64)
        else:
            pred = out[0]  # (4 + C, N)
            class_scores = pred[4:]
            ids = np.argmax(class_scores, axis=0).astype(np.int64)
            scores = np.take_along_axis(class_scores, ids[None], axis=0)[0].astype(np.float64)
            keep = scores >= self.score_threshold
            cx, cy, w, h = (pred[k, keep].astype(np.float64) for k in range(4))
            boxes = np.column_stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])
            scores, ids = scores[keep], ids[keep]
        keep = scores >= self.score_threshold
        if allowed is not None:
            keep &= np.isin(ids, allowed)
        keep &= np.all(np.isfinite(boxes), axis=1) & np.isfinite(scores)
        # an empty or inverted box (negative width or height) is no detection, and in NMS it would suppress others
        keep &= (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        return boxes[keep], np.minimum(scores[keep], 1.0), ids[keep]

    def _nms(self, boxes: FloatArray, scores: FloatArray, ids: NDArray[np.int64]) -> NDArray[np.intp]:
        order = np.argsort(-scores, kind='stable')[:MAX_NMS]
        boxes, scores, ids = boxes[order], scores[order], ids[order]
        xywh = np.column_stack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]])
        # NMSBoxesBatched keeps scores strictly above its threshold and uses only their order: shift them to >= 1.
        shifted = scores - float(scores.min()) + 1.0
        keep = cv2.dnn.NMSBoxesBatched(xywh.tolist(), shifted.tolist(), ids.astype(np.int32).tolist(), 0.0,
                                       self.nms_iou)
        return order[np.asarray(keep, dtype=np.intp).reshape(-1)]

    def preprocess(self, bgr: NDArray[np.uint8]) -> tuple[NDArray[Any], float, int, int]:
        """Letterbox, RGB, 0-1, NCHW: the model's input blob and the letterbox (gain, left, top)."""
        padded, gain, left, top = letterbox(bgr, self.input_w, self.input_h)
        rgb = cv2.cvtColor(padded, cv2.COLOR_BGR2RGB)
        blob = (rgb.transpose(2, 0, 1)[None].astype(np.float32) / np.float32(255.0)).astype(self._dtype, copy=False)
        return np.ascontiguousarray(blob), gain, left, top

    def infer(self, blob: NDArray[Any]) -> NDArray[np.float32]:
        """The model's raw output for an input blob (:meth:`preprocess`)."""
        return self._run(blob)

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect in a BGR image; boxes in its pixels, sorted by score."""
        width, height = check_image(bgr)
        blob, gain, left, top = self.preprocess(bgr)
        boxes, scores, ids = self._candidates(self.infer(blob))
        if self.layout == 'yolov8' and len(boxes):
            keep = self._nms(boxes, scores, ids)
            boxes, scores, ids = boxes[keep], scores[keep], ids[keep]
        image_boxes = (boxes - np.array([left, top, left, top], dtype=np.float64)) / gain
        names = [self._class_name(int(i)) for i in ids]
        return to_pedestrians(image_boxes, scores, names, width, height, self.score_threshold, self.classes,
                              self.max_detections)

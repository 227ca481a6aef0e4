"""The ``fasterrcnn`` backend: the paper's torchvision Faster R-CNN (optional torch / torchvision)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.detection.base import (
    DEFAULT_SCORE_THRESHOLDS,
    Configurable,
    check_common,
    check_image,
    to_pedestrians,
)
from zone_group_ros.errors import ConfigError, DetectorError
from zone_group_ros.types import Pedestrian

TORCH_INSTALL_HINT: Final[str] = 'pip install torch==2.14.1 torchvision==0.29.1'
# ---------------------------------------------------------------------------------------------------------------
# Faster R-CNN (torchvision, optional)


def _import_torch() -> tuple[Any, Any]:
    try:
        import torch
        import torchvision
    except ImportError as exc:
        raise DetectorError(f'the fasterrcnn backend needs torch and torchvision, which are not installed '
                            f'({exc.name}): {TORCH_INSTALL_HINT}') from exc
    return torch, torchvision


class FasterRCNNDetector(Configurable):
    """torchvision ``fasterrcnn_resnet50_fpn`` (COCO), the paper's detector.

    Parameters
    ----------
    weights_path
        A ``state_dict`` file (``torch.save(model.state_dict(), path)``); ``''``: torchvision's own COCO weights
        (``weights='DEFAULT'``, downloaded once into torch's cache, so it needs network the first time);
        ``'none'``: untrained weights (tests and timing only).
    device
        ``cpu``, ``cuda`` or ``cuda:<index>``.
    min_size, max_size
        torchvision's internal resize (the shorter side is scaled to ``min_size``, the longer capped at
        ``max_size``); smaller is faster on CPU and loses small people.
    num_threads
        torch intra-op threads on CPU; 0 leaves torch's default.
    """

    name = 'fasterrcnn'

    def __init__(self, *, weights_path: str | Path = '', device: str = 'cpu',
                 score_threshold: float = DEFAULT_SCORE_THRESHOLDS['fasterrcnn'], classes: Sequence[str] = ('person',),
                 max_detections: int = 100, min_size: int = 800, max_size: int = 1333, num_threads: int = 0) -> None:
        self.classes = check_common(score_threshold, classes, max_detections)
        if device != 'cpu' and device != 'cuda' and not (device.startswith('cuda:') and device[5:].isdigit()):
            raise ConfigError(f"device must be 'cpu', 'cuda' or 'cuda:<index>', got '{device}'")
        if min_size < 1 or max_size < min_size:
            raise ConfigError(f'need 1 <= min_size <= max_size, got {min_size} and {max_size}')
        if num_threads < 0:
            raise ConfigError(f'num_threads must be >= 0, got {num_threads}')
        torch, _ = _import_torch()  # (torchvision: imported below, its import checked here)
        if device.startswith('cuda') and not torch.cuda.is_available():
            raise DetectorError(f"device '{device}' requested but torch.cuda.is_available() is False")
        if num_threads:
            torch.set_num_threads(num_threads)
        from torchvision.models.detection import (
            FasterRCNN_ResNet50_FPN_Weights,
            fasterrcnn_resnet50_fpn,
        )

        self.score_threshold = float(score_threshold)
        self.max_detections = int(max_detections)
        self.device = device
        self.category_names: list[str] = list(FasterRCNN_ResNet50_FPN_Weights.COCO_V1.meta['categories'])
        common = dict(box_score_thresh=float(np.clip(self.score_threshold, 0.0, 1.0)), min_size=int(min_size),
                      max_size=int(max_size), box_detections_per_img=max(100, self.max_detections))
        path = str(weights_path)
        if path == '':
            try:
                model = fasterrcnn_resnet50_fpn(weights=FasterRCNN_ResNet50_FPN_Weights.DEFAULT, **common)
            except Exception as exc:  # urllib / hub errors when offline
                raise DetectorError(f'cannot get torchvision\'s fasterrcnn_resnet50_fpn COCO weights ({exc}); '
                                    f'set weights_path to a local state-dict file') from exc
            self.weights = 'torchvision DEFAULT'
        else:
            model = fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=91, **common)
            if path != 'none':
                self._load_state_dict(torch, model, Path(path))
            self.weights = path
        self._torch = torch
        self._model = model.to(device).eval()

    @staticmethod
    def _load_state_dict(torch: Any, model: Any, path: Path) -> None:
        if not path.is_file():
            raise DetectorError(f'weights file {path} does not exist')
        try:
            state = torch.load(path, map_location='cpu', weights_only=True)
        except Exception as exc:  # pickle / zip errors
            raise DetectorError(f'cannot read weights file {path}: {exc}') from exc
        if not isinstance(state, dict):
            raise DetectorError(f'weights file {path} holds a {type(state).__name__}, not a state_dict')
        try:
            result = model.load_state_dict(state, strict=False)
        except RuntimeError as exc:  # shape mismatches raise even when strict=False
            detail = str(exc).split('\n')[-1].strip()
            raise DetectorError(f'weights file {path} does not fit fasterrcnn_resnet50_fpn: {detail}') from exc
        if result.missing_keys or result.unexpected_keys:
            raise DetectorError(
                f'weights file {path} does not fit fasterrcnn_resnet50_fpn: {len(result.missing_keys)} missing '
                f'keys, {len(result.unexpected_keys)} unexpected keys (first: '
                f'{(list(result.missing_keys) + list(result.unexpected_keys))[0]})')

    def detect(self, bgr: NDArray[np.uint8]) -> list[Pedestrian]:
        """Detect pedestrians in a BGR image."""
        width, height = check_image(bgr)
        torch = self._torch
        rgb = np.ascontiguousarray(bgr[:, :, ::-1])
        with torch.inference_mode():
            tensor = torch.from_numpy(rgb).to(self.device).permute(2, 0, 1).float().div_(255.0)
            result = self._model([tensor])[0]
        boxes = result['boxes'].cpu().numpy().astype(np.float64)
        scores = result['scores'].cpu().numpy().astype(np.float64)
        labels = result['labels'].cpu().numpy()
        names = [self.category_names[i] if 0 <= i < len(self.category_names) else f'class_{i}' for i in labels]
        return to_pedestrians(boxes, scores, names, width, height, self.score_threshold, self.classes,
                              self.max_detections)



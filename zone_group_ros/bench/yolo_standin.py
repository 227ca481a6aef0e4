"""A stand-in for an exported YOLO11n, for timing the ``onnx`` backend where no trained weights can be had.

The network has YOLO11n's interface and about its cost, with random weights: input ``images`` 1x3x640x640, output
``output0`` 1x84x8400 (4 box values + 80 COCO classes for the 80x80 + 40x40 + 20x20 anchor points of strides 8,
16, 32), decoded the way Ultralytics' ``Detect`` head decodes it in an export (DFL softmax over 16 bins per box
side, anchor points, stride scaling, sigmoid class scores). Inside: a YOLO11-style CSP backbone (Conv-SiLU,
C3k2-like blocks with YOLO11n's expansion ratios, SPPF) at YOLO11n's widths (16-256 channels), a PAN neck, and
decoupled heads (a depthwise-separable class branch as in YOLO11). Its convolutions come to 6.56 GFLOPs (torch's
FlopCounterMode, 2 per multiply-add, the convention of the 6.5 GFLOPs Ultralytics gives for YOLO11n) and it has
2.63 M parameters (YOLO11n: 2.6 M); :func:`count_gflops` measures it.

It is not YOLO11n (C3k simplified to one bottleneck, no C2PSA attention block, BatchNorm already folded away,
weights random): its timings stand for a model of that size and layout, not for YOLO11n itself. Needs torch (an
optional dependency).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

INPUT_SIZE = 640
NUM_CLASSES = 80
STRIDES = (8, 16, 32)
REG_MAX = 16


def _blocks() -> tuple[Any, Any, Any]:
    """The YOLO11-style building blocks ``Conv``, ``C2f`` and ``SPPF`` (torch classes, defined here because torch
    is imported lazily: it is an optional dependency)."""
    import torch
    from torch import nn

    class Conv(nn.Sequential):
        def __init__(self, c1: int, c2: int, k: int = 1, s: int = 1, groups: int = 1) -> None:
            super().__init__(nn.Conv2d(c1, c2, k, s, k // 2, groups=groups), nn.SiLU())

    class Bottleneck(nn.Module):
        def __init__(self, c: int, e: float) -> None:
            super().__init__()
            self.cv1, self.cv2 = Conv(c, int(c * e), 3), Conv(int(c * e), c, 3)

        def forward(self, x: Any) -> Any:
            return x + self.cv2(self.cv1(x))

    class C2f(nn.Module):
        """YOLO11n's C3k2 with one inner block: a half-width bottleneck, or (``c3k``) a full-width one standing
        for its C3k."""

        def __init__(self, c1: int, c2: int, e: float = 0.5, c3k: bool = False) -> None:
            super().__init__()
            self.c = int(c2 * e)
            self.cv1 = Conv(c1, 2 * self.c)
            self.m = Bottleneck(self.c, 1.0 if c3k else 0.5)
            self.cv2 = Conv(3 * self.c, c2)

        def forward(self, x: Any) -> Any:
            a, b = self.cv1(x).chunk(2, 1)
            return self.cv2(torch.cat([a, b, self.m(b)], 1))

    class SPPF(nn.Module):
        def __init__(self, c: int) -> None:
            super().__init__()
            self.cv1, self.cv2 = Conv(c, c // 2), Conv(c * 2, c)
            self.pool = nn.MaxPool2d(5, 1, 2)

        def forward(self, x: Any) -> Any:
            y = [self.cv1(x)]
            for _ in range(3):
                y.append(self.pool(y[-1]))
            return self.cv2(torch.cat(y, 1))

    return Conv, C2f, SPPF


def build_model(seed: int = 0) -> Any:
    """The stand-in as a torch ``nn.Module`` in eval mode (random weights from ``seed``)."""
    import torch
    from torch import nn

    torch.manual_seed(seed)
    Conv, C2f, SPPF = _blocks()

    class StandIn(nn.Module):
        # the buffers registered below (nn.Module types attributes it does not know as Tensor | Module)
        anchors: torch.Tensor
        strides: torch.Tensor
        bins: torch.Tensor

        def __init__(self) -> None:
            super().__init__()
            self.stem = nn.Sequential(Conv(3, 16, 3, 2), Conv(16, 32, 3, 2), C2f(32, 64, 0.25))
            self.p3 = nn.Sequential(Conv(64, 64, 3, 2), C2f(64, 128, 0.25))
            self.p4 = nn.Sequential(Conv(128, 128, 3, 2), C2f(128, 128, c3k=True))
            self.p5 = nn.Sequential(Conv(128, 256, 3, 2), C2f(256, 256, c3k=True), SPPF(256))
            self.up = nn.Upsample(scale_factor=2, mode='nearest')
            self.top4, self.top3 = C2f(384, 128), C2f(256, 64)
            self.down3, self.bot4 = Conv(64, 64, 3, 2), C2f(192, 128)
            self.down4, self.bot5 = Conv(128, 128, 3, 2), C2f(384, 256, c3k=True)
            chans = (64, 128, 256)
            self.box = nn.ModuleList(nn.Sequential(Conv(c, 64, 3), Conv(64, 64, 3), nn.Conv2d(64, 4 * REG_MAX, 1))
                                     for c in chans)
            heads = [nn.Sequential(Conv(c, c, 3, groups=c), Conv(c, 80), Conv(80, 80, 3, groups=80), Conv(80, 80),
                                   nn.Conv2d(80, NUM_CLASSES, 1)) for c in chans]
            self.cls = nn.ModuleList(heads)
            for head, s in zip(heads, STRIDES):  # Ultralytics' prior: few confident boxes on random input
                logits = head[-1]  # (get_parameter: typed, where the attributes of a Module are not)
                logits.get_parameter('bias').data.fill_(math.log(5 / NUM_CLASSES / (INPUT_SIZE / s) ** 2))
                logits.get_parameter('weight').data.mul_(0.01)
            anchors, strides = [], []
            for s in STRIDES:
                n = INPUT_SIZE // s
                ys, xs = torch.meshgrid(torch.arange(n) + 0.5, torch.arange(n) + 0.5, indexing='ij')
                anchors.append(torch.stack([xs.reshape(-1), ys.reshape(-1)]))
                strides.append(torch.full((n * n,), float(s)))
            self.register_buffer('anchors', torch.cat(anchors, 1)[None])   # 1 x 2 x 8400
            self.register_buffer('strides', torch.cat(strides)[None, None])  # 1 x 1 x 8400
            self.register_buffer('bins', torch.arange(REG_MAX, dtype=torch.float32).view(1, REG_MAX, 1, 1))

        def forward(self, x: Any) -> Any:
            p3 = self.p3(self.stem(x))
            p4 = self.p4(p3)
            p5 = self.p5(p4)
            t4 = self.top4(torch.cat([self.up(p5), p4], 1))
            o3 = self.top3(torch.cat([self.up(t4), p3], 1))
            o4 = self.bot4(torch.cat([self.down3(o3), t4], 1))
            o5 = self.bot5(torch.cat([self.down4(o4), p5], 1))
            feats = [torch.cat([b(f), c(f)], 1).flatten(2) for f, b, c in zip((o3, o4, o5), self.box, self.cls)]
            y = torch.cat(feats, 2)  # 1 x (64 + 80) x 8400
            box, cls = y[:, :4 * REG_MAX], y[:, 4 * REG_MAX:]
            a = box.shape[2]
            dist = (box.view(1, 4, REG_MAX, a).transpose(2, 1).softmax(1) * self.bins).sum(1)  # DFL: 1 x 4 x A
            lt, rb = dist[:, :2], dist[:, 2:]
            x1y1, x2y2 = self.anchors - lt, self.anchors + rb
            xywh = torch.cat([(x1y1 + x2y2) / 2, x2y2 - x1y1], 1) * self.strides
            return torch.cat([xywh, cls.sigmoid()], 1)

    return StandIn().eval()


def count_gflops(model: Any) -> float:
    """GFLOPs of one 640x640 forward pass (torch's FlopCounterMode: 2 FLOPs per multiply-add)."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counter:
        model(torch.zeros(1, 3, INPUT_SIZE, INPUT_SIZE))
    return counter.get_total_flops() / 1e9


def export_standin(path: Path, seed: int = 0, opset: int = 17) -> tuple[Path, float]:
    """Export the stand-in to ``path`` as Ultralytics exports (``dynamic=False``, opset 17, input ``images``,
    output ``output0``, ``names`` metadata); returns the path and its GFLOPs.

    Raises
    ------
    DetectorError
        When torch is not installed.
    """
    import onnx

    from zone_group_ros.detection.fasterrcnn import TORCH_INSTALL_HINT
    from zone_group_ros.detection.onnx_yolo import COCO80
    from zone_group_ros.errors import DetectorError

    try:
        import torch
    except ImportError as exc:
        raise DetectorError(f'the YOLO11n-shaped stand-in model is built with torch, which is not installed: '
                            f'{TORCH_INSTALL_HINT} (or pass --onnx MODEL)') from exc
    model = build_model(seed)
    gflops = count_gflops(model)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The TorchScript exporter (dynamo=False), as Ultralytics' own export uses; torch warns that it is legacy.
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        torch.onnx.export(model, (torch.zeros(1, 3, INPUT_SIZE, INPUT_SIZE),), str(path), input_names=['images'],
                          output_names=['output0'], opset_version=opset, dynamo=False)
    proto = onnx.load(str(path))
    onnx.helper.set_model_props(proto, {'names': repr(dict(enumerate(COCO80))), 'task': 'detect', 'stride': '32',
                                        'imgsz': f'[{INPUT_SIZE}, {INPUT_SIZE}]',
                                        'description': 'zone_group_ros YOLO11n-shaped stand-in, random weights'})
    onnx.save(proto, str(path))
    return path, gflops

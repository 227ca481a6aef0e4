"""``zone-group bench detectors``: ms per frame of Faster R-CNN and the ``onnx`` backend, on CPU and a GPU.

The GPU check anyone with an NVIDIA GPU runs in one command (``--device cuda``, or ``tensorrt`` for onnxruntime's
TensorRT provider; Faster R-CNN then runs on CUDA)::

    zone-group bench detectors --device cuda
    zone-group bench detectors --device cuda --onnx yolo11n.onnx     # a real export instead of the stand-in

For each backend, on the CPU and then on ``--device``, at each ``--sizes`` (default 960x540 and 1920x1080): the
mean and median ``detect()`` time per frame after ``--warmup`` untimed frames (the image's letterbox / resize,
inference, post-processing and NMS included), its median in process CPU time (all threads: steadier than wall time
on a shared machine, meaningless on a GPU), and for ``onnx`` the model's own run time (``session.run`` on the
prepared input). A device that cannot run (no CUDA in torch, no CUDAExecutionProvider in onnxruntime) is printed
as ``n/a`` with the reason, and the exit code is then 1.

The frame is a fixed synthetic 1920x1080 image (blurred noise; resized to each size): content hardly changes these
times, since Faster R-CNN runs with untrained weights (``weights_path none``: 1000 proposals either way) and the
onnx stand-in's random weights give no confident box. The onnx model is, unless ``--onnx`` names one, the
YOLO11n-shaped stand-in of :mod:`zone_group_ros.bench.yolo_standin` (6.56 GFLOPs, 1x3x640x640 in, 1x84x8400 out),
exported to a temporary file with torch. Benchmarks print; they assert nothing.
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ConfigError, ZoneGroupError

BACKENDS = ('fasterrcnn', 'onnx')
#: Timed too when asked for (CPU only: OpenCV's HOG has no GPU path here): plain HOG, and zone_hog, the default
#: backend, whose keyframe must finish within the keyframe period (under 300 ms for 1920x1080 on the 2-core machine).
CPU_BACKENDS = ('hog', 'zone_hog')


def _sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for part in text.split(','):
        try:
            w, h = (int(v) for v in part.lower().split('x'))
        except ValueError:
            raise argparse.ArgumentTypeError(f"sizes must look like 960x540,1920x1080, got '{text}'") from None
        if w < 1 or h < 1:
            raise argparse.ArgumentTypeError(f"sizes must be positive, got '{part}'")
        out.append((w, h))
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench detectors`` (all with defaults)."""
    parser.add_argument('--device', default='cpu',
                        help='accelerator timed beside the CPU: cuda, cuda:N or tensorrt (default cpu: CPU only)')
    parser.add_argument('--backends', default=','.join(BACKENDS),
                        help='comma-separated (default fasterrcnn,onnx; hog and zone_hog: CPU only)')
    parser.add_argument('--sizes', type=_sizes, default=_sizes('960x540,1920x1080'), help='WxH,WxH,...')
    parser.add_argument('--frames', type=int, default=10, help='timed frames per size (default 10)')
    parser.add_argument('--cpu-fasterrcnn-frames', type=int, default=2,
                        help='timed frames of fasterrcnn on the CPU, seconds each (default 2)')
    parser.add_argument('--warmup', type=int, default=2, help='untimed frames first, per size (default 2)')
    parser.add_argument('--onnx', type=Path, default=None, metavar='MODEL',
                        help='exported YOLO model to time (default: the YOLO11n-shaped stand-in)')
    parser.add_argument('--threads', type=int, default=0,
                        help='CPU threads for onnxruntime and torch (default 0: their default, one per core)')


def bench_frame(width: int, height: int) -> NDArray[np.uint8]:
    """The fixed test frame at a size: blurred uniform noise, made at 1920x1080 and resized."""
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.integers(0, 256, (1080, 1920, 3), dtype=np.uint8), (0, 0), 3)
    return cv2.resize(base, (width, height), interpolation=cv2.INTER_AREA).astype(np.uint8, copy=False)


def _time(fn: Callable[[], Any], frames: int, warmup: int) -> tuple[list[float], list[float]]:
    """Wall and process-CPU milliseconds of each call after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(frames):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(1000.0 * (time.perf_counter() - start))
        cpu.append(1000.0 * (time.process_time() - start_cpu))
    return wall, cpu


def _environment(args: argparse.Namespace) -> str:
    import onnxruntime as ort

    parts = [f'onnxruntime {ort.__version__} (providers: {", ".join(ort.get_available_providers())})']
    try:
        import torch

        cuda = torch.cuda.get_device_name(0) if torch.cuda.is_available() else 'not available'
        parts.append(f'torch {torch.__version__} (cuda: {cuda})')
    except ImportError:
        parts.append('torch not installed')
    parts.append(f'{os.cpu_count()} CPU cores, threads {args.threads or "default"}')
    return '; '.join(parts)


def _make(backend: str, device: str, model: Path | None, threads: int) -> Any:
    from zone_group_ros.detection.factory import make_detector

    if backend in CPU_BACKENDS:
        return make_detector(backend)
    if backend == 'fasterrcnn':
        return make_detector('fasterrcnn', weights_path='none', device='cuda' if device.startswith('tensorrt')
                             else device, score_threshold=None, num_threads=threads if device == 'cpu' else 0)
    return make_detector('onnx', weights_path=str(model), device=device, score_threshold=None, classes=(),
                         num_threads=threads)


def run(args: argparse.Namespace) -> int:
    """Print the table; exit code 1 when a requested device could not run."""
    backends = [b.strip() for b in args.backends.split(',') if b.strip()]
    unknown = [b for b in backends if b not in BACKENDS + CPU_BACKENDS]
    if unknown:
        raise ConfigError(f"bench detectors times {', '.join(BACKENDS + CPU_BACKENDS)}, not {', '.join(unknown)}")
    if args.frames < 1 or args.cpu_fasterrcnn_frames < 1 or args.warmup < 0 or args.threads < 0:
        raise ConfigError('--frames and --cpu-fasterrcnn-frames must be >= 1, --warmup and --threads >= 0')
    devices = ['cpu'] + ([args.device] if args.device != 'cpu' else [])
    print(f'bench detectors: {_environment(args)}', flush=True)
    status = 0
    with tempfile.TemporaryDirectory(prefix='zone_group_bench_') as tmp:
        model = args.onnx
        if 'onnx' in backends and model is None:
            from zone_group_ros.bench.yolo_standin import export_standin

            model, gflops = export_standin(Path(tmp) / 'yolo11n_standin.onnx')
            print(f'onnx model: YOLO11n-shaped stand-in, random weights, {gflops:.2f} GFLOPs, 1x3x640x640 -> '
                  f'1x84x8400, opset 17 ({model.stat().st_size / 1e6:.1f} MB)', flush=True)
        elif 'onnx' in backends:
            print(f'onnx model: {model}', flush=True)
        print(f"{'backend':11s} {'device':10s} {'size':>9s}  {'frames':>6s}  {'detect ms mean':>14s} "
              f"{'median':>8s}  {'cpu ms median':>13s}  {'inference ms median':>19s}", flush=True)
        for backend in backends:
            for device in devices if backend not in CPU_BACKENDS else ['cpu']:
                try:
                    detector = _make(backend, device, model, args.threads)
                except ZoneGroupError as exc:
                    print(f'{backend:11s} {device:10s} n/a: {exc}', flush=True)
                    status = 1
                    continue
                frames = args.cpu_fasterrcnn_frames if (backend, device) == ('fasterrcnn', 'cpu') else args.frames
                for w, h in args.sizes:
                    image = bench_frame(w, h)
                    try:
                        total, cpu = _time(functools.partial(detector.detect, image), frames, args.warmup)
                        infer = '-'
                        if backend == 'onnx':
                            blob = detector.preprocess(image)[0]
                            infer = f'{float(np.median(_time(functools.partial(detector.infer, blob), frames, 1)[0])):.1f}'
                    except ZoneGroupError as exc:
                        print(f'{backend:11s} {device:10s} {w}x{h}: failed: {exc}', flush=True)
                        status = 1
                        continue
                    print(f'{backend:11s} {device:10s} {f"{w}x{h}":>9s}  {frames:6d}  {np.mean(total):14.1f} '
                          f'{np.median(total):8.1f}  {np.median(cpu):13.1f}  {infer:>19s}', flush=True)
                del detector
    return status

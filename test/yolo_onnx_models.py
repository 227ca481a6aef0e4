"""Tiny ONNX models in the two output layouts of exported YOLO models, built with the ``onnx`` helper API.

- :func:`constant_model`: the output is a given tensor, whatever the input (the input is still read, times 0).
- :func:`box_finder_model`: the output is one candidate whose box is the bounding box, in input pixels, of the
  input's "red" pixels (R in (0.7, 1.5), B < 0.3 after the backend's preprocessing), plus padding candidates of
  score 0. A backend that does not turn BGR into RGB, scale to 0-1, or letterbox as Ultralytics does, misses or
  misplaces it.

Used by test_onnx_detector.py, test_onnx_detector_node.py and test_public_detections.py (not a test module).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 17


def _save(graph: onnx.GraphProto, path: Path, metadata: dict[str, str] | None) -> Path:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid('', OPSET)])
    model.ir_version = 8
    if metadata:
        helper.set_model_props(model, metadata)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def _input(size: tuple[int, int] | None, elem_type: int = TensorProto.FLOAT) -> onnx.ValueInfoProto:
    """``images``: [1, 3, H, W] (size = (W, H)) or dynamic [batch, 3, height, width]."""
    dims: list[int | str] = [1, 3, size[1], size[0]] if size else ['batch', 3, 'height', 'width']
    return helper.make_tensor_value_info('images', elem_type, dims)


def constant_model(path: Path, output: np.ndarray, size: tuple[int, int] | None = (640, 640),
                   metadata: dict[str, str] | None = None, elem_type: int = TensorProto.FLOAT) -> Path:
    """A model whose output ``output0`` is ``output`` (float32) for any input of its input shape."""
    const = numpy_helper.from_array(np.asarray(output, dtype=np.float32), 'table')
    nodes = [
        helper.make_node('Cast', ['images'], ['images_f'], to=TensorProto.FLOAT),
        helper.make_node('ReduceMean', ['images_f'], ['mean'], keepdims=0),
        helper.make_node('Mul', ['mean', 'zero'], ['nothing']),
        helper.make_node('Add', ['table', 'nothing'], ['output0']),
    ]
    graph = helper.make_graph(nodes, 'constant', [_input(size, elem_type)],
                              [helper.make_tensor_value_info('output0', TensorProto.FLOAT, list(output.shape))],
                              initializer=[const, numpy_helper.from_array(np.array(0.0, np.float32), 'zero')])
    return _save(graph, path, metadata)


def yolov8_output(candidates: list[tuple[float, float, float, float, dict[int, float]]], num_classes: int,
                  n: int) -> np.ndarray:
    """``[1, 4 + C, n]``: candidates (cx, cy, w, h, {class id: score}) then zero-score padding."""
    out = np.zeros((1, 4 + num_classes, n), np.float32)
    out[0, 2:4, :] = 1.0  # padding: 1x1 boxes of score 0
    for k, (cx, cy, w, h, scores) in enumerate(candidates):
        out[0, :4, k] = (cx, cy, w, h)
        for c, s in scores.items():
            out[0, 4 + c, k] = s
    return out


def end2end_output(rows: list[tuple[float, float, float, float, float, int]], n: int = 300) -> np.ndarray:
    """``[1, n, 6]``: rows (x1, y1, x2, y2, score, class) then zero rows."""
    out = np.zeros((1, n, 6), np.float32)
    for k, row in enumerate(rows):
        out[0, k] = row
    return out


def box_finder_model(path: Path, layout: str = 'yolov8', size: tuple[int, int] | None = (640, 640),
                     num_classes: int = 80, class_id: int = 0, score: float = 0.9, n: int = 200,
                     metadata: dict[str, str] | None = None) -> Path:
    """A model that "detects" the red pixels' bounding box (see the module docstring); ``n`` candidates."""
    f = TensorProto.FLOAT

    def const(name: str, value: object, dtype: type = np.float32) -> onnx.TensorProto:
        return numpy_helper.from_array(np.asarray(value, dtype=dtype), name)

    inits = [const('c0', [0], np.int64), const('c1', [1], np.int64), const('c2', [2], np.int64),
             const('c3', [3], np.int64), const('ax1', [1], np.int64), const('lo', 0.7), const('hi', 1.5),
             const('blue_max', 0.3), const('half', 0.5), const('one', 1.0)]
    nodes = [
        helper.make_node('Slice', ['images', 'c0', 'c1', 'ax1'], ['r']),
        helper.make_node('Slice', ['images', 'c2', 'c3', 'ax1'], ['b']),
        helper.make_node('Greater', ['r', 'lo'], ['r_lo']),
        helper.make_node('Less', ['r', 'hi'], ['r_hi']),
        helper.make_node('Less', ['b', 'blue_max'], ['b_lo']),
        helper.make_node('And', ['r_lo', 'r_hi'], ['r_in']),
        helper.make_node('And', ['r_in', 'b_lo'], ['mask']),
        helper.make_node('Cast', ['mask'], ['maskf'], to=f),
        helper.make_node('ReduceMax', ['maskf'], ['cols'], axes=[0, 1, 2], keepdims=0),  # [W]
        helper.make_node('ReduceMax', ['maskf'], ['rows'], axes=[0, 1, 3], keepdims=0),  # [H]
        helper.make_node('ArgMax', ['cols'], ['x1i'], axis=0, keepdims=1),
        helper.make_node('ArgMax', ['cols'], ['x2l'], axis=0, keepdims=1, select_last_index=1),
        helper.make_node('ArgMax', ['rows'], ['y1i'], axis=0, keepdims=1),
        helper.make_node('ArgMax', ['rows'], ['y2l'], axis=0, keepdims=1, select_last_index=1),
    ]
    for name in ('x1i', 'x2l', 'y1i', 'y2l'):
        nodes.append(helper.make_node('Cast', [name], [name + 'f'], to=f))
    nodes += [helper.make_node('Add', ['x2lf', 'one'], ['x2']), helper.make_node('Add', ['y2lf', 'one'], ['y2'])]
    if layout == 'yolov8':
        nodes += [
            helper.make_node('Add', ['x1if', 'x2'], ['sx']), helper.make_node('Mul', ['sx', 'half'], ['cx']),
            helper.make_node('Add', ['y1if', 'y2'], ['sy']), helper.make_node('Mul', ['sy', 'half'], ['cy']),
            helper.make_node('Sub', ['x2', 'x1if'], ['w']), helper.make_node('Sub', ['y2', 'y1if'], ['h']),
            helper.make_node('Concat', ['cx', 'cy', 'w', 'h'], ['xywh'], axis=0),
            helper.make_node('Reshape', ['xywh', 'shape41'], ['xywh41']),
            helper.make_node('Concat', ['xywh41', 'scores'], ['column'], axis=0),
            helper.make_node('Concat', ['column', 'padding'], ['table'], axis=1),
            helper.make_node('Unsqueeze', ['table', 'c0'], ['output0']),
        ]
        scores = np.zeros((num_classes, 1), np.float32)
        scores[class_id] = score
        padding = yolov8_output([], num_classes, n - 1)[0]
        inits += [const('shape41', [4, 1], np.int64), const('scores', scores), const('padding', padding)]
        out_shape = [1, 4 + num_classes, n]
    else:
        nodes += [
            helper.make_node('Concat', ['x1if', 'y1if', 'x2', 'y2', 'score_cls'], ['row'], axis=0),
            helper.make_node('Reshape', ['row', 'shape16'], ['row16']),
            helper.make_node('Concat', ['row16', 'padding'], ['table'], axis=0),
            helper.make_node('Unsqueeze', ['table', 'c0'], ['output0']),
        ]
        inits += [const('shape16', [1, 6], np.int64), const('score_cls', [score, float(class_id)]),
                  const('padding', end2end_output([], n - 1)[0])]
        out_shape = [1, n, 6]
    graph = helper.make_graph(nodes, 'box_finder', [_input(size)],
                              [helper.make_tensor_value_info('output0', f, out_shape)], initializer=inits)
    return _save(graph, path, metadata)


def coco_names_metadata(names: list[str]) -> dict[str, str]:
    """Ultralytics' ``names`` metadata entry: the repr of ``{id: name}``."""
    return {'names': repr(dict(enumerate(names))), 'task': 'detect', 'stride': '32'}

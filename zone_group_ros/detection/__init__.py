"""Pedestrian detectors: one ``detect(bgr) -> list[Pedestrian]`` protocol, five backends and a factory.

Modules: ``base`` (the protocol, checks, NMS, tiling), one module per backend (``zone_aware``, ``ssdlite``, ``hog``,
``fasterrcnn``, ``onnx_yolo``), ``factory`` (``make_detector`` by name), ``stamp_match`` (the ``ground_truth``
oracle's stamp matching). Recall / precision against ground truth: ``zone_group_ros.evaluation.detection``.

The paper (Section III-A) detects pedestrians with Faster R-CNN on every keyframe; its groups are then built from the
boxes' foot points. The backends here:

- ``zone_hog`` (default, ``zone_aware``): HOG passes over the bands around the far line (the near part at scale 1,
  the far band upscaled, OpenCV's Daimler 48x96 model on the smallest), merged by NMS.
- ``ssdlite`` (offline): SSDLite-MobileNetV2 person model (MIT, converted to ONNX once, see
  ``docs/ssdlite-onnx.md``) run with onnxruntime; optional tiling (the full frame plus overlapping tiles, merged
  with NMS) for the small, far-away pedestrians a 300x300 input misses.
- ``hog``: OpenCV's HOG + linear SVM people detector (no weights); its boxes are shrunk from the detection
  window's margin (see :data:`HOG_SHRINK_SIDE`).
- ``fasterrcnn``: the paper's detector, torchvision ``fasterrcnn_resnet50_fpn`` (optional dependency: torch and
  torchvision), COCO weights from a local state-dict file or torchvision's own download.
- ``onnx``: a user's YOLO model exported to ONNX (YOLOv8 / YOLO11 ``[1, 4+C, N]`` or end-to-end ``[1, N, 6]``
  outputs), Ultralytics' letterbox preprocessing, onnxruntime on CPU, CUDA or TensorRT.

Every backend returns the pedestrians sorted by descending score, with ``id`` = index in that order, boxes clipped
to the image, filtered by score threshold and class and cut to ``max_detections``. The ``ground_truth`` oracle of the
detector node is not a detector (it republishes recorded boxes) and lives in the node.
"""


# Parameters for MOT17 (1920x1080 street scenes from a standing human-view camera), with the paper's settings.
# Load with: grouping_node --ros-args --params-file config/mot17.yaml   (or zone-group group --config ...)
/**/grouping_node:
  ros__parameters:
    method: z-dbscan              # kmeans | dbscan | grid | z-kmeans | z-dbscan (the paper's best)
    pedestrian_classes: ['1', '-1', 'person']   # MOT gt class 1; -1: class absent (det.txt); person: detectors
    require_consider: true        # drop gt rows with the consider flag 0
    min_visibility: 0.0           # keep every visible fraction
    horizon_ratio: 0.5            # paper: drop pedestrians whose foot line is above half the image height
    eps_ratio: 1.5                # Z-DBSCAN eps = mean box width in the zone x eps_ratio (value: ours)
    kmeans_k_min: 4               # paper: k window 4..8 on MOT17-02
    kmeans_k_max: 8
    zone_kmeans_k_min: 1
    zone_kmeans_k_max: 4
    grid_columns: 4               # paper Table 6: 4 x 7 (columns x rows) best on MOT17-02
    grid_rows: 7
    zone_gap_ratio: 0.5           # paper: divider where the foot-line gap exceeds half the mean box width
    min_zone_dividers: 2          # paper: fewer than two dividers -> fixed dividers
    fixed_zone_dividers: [0.6, 0.7, 0.85]   # fractions of the image height (the paper does not give its values)
    image_width: 1920             # used only when the input does not carry the image size
    image_height: 1080

# Detector (zone_group_ros.ros.detector_node). Bags carry the dataset's JPEG/PNG images.
/**/detector_node:
  ros__parameters:
    input_type: compressed        # subscribes camera/image_raw/compressed
    image_topic: camera/image_raw
    qos_reliability: reliable     # replays lose no image (the bag player publishes reliable); best_effort for a
                                  # sensor-data camera driver
    keyframe_interval: 10         # the paper: detect and group on every 10th frame, track in between
    backend: ssdlite              # ssdlite (offline default) | hog | fasterrcnn (the paper's) | onnx | ground_truth
                                  # | recorded (public detections: config/mot17-public.yaml)
    score_threshold: -1.0         # negative: the backend's default (ssdlite 0.3, fasterrcnn 0.5)
    max_detections: 1000          # does not cut a crowd (the node default)
    classes: ['person']
    tiling: true                  # frame + 2x2 tiles: MOT17 recall 0.10 -> 0.22 at ~4x the time
    weights_path: ''              # fasterrcnn: a state-dict file; '' downloads torchvision's COCO weights
    device: cpu
    ground_truth_topic: ground_truth/pedestrians
    ground_truth_wait: 1.0

# Tracker (zone_group_ros.ros.tracker_node): one /pedestrian_groups message per image.
/**/tracker_node:
  ros__parameters:
    input_type: compressed        # subscribes camera/image_raw/compressed, like the detector
    image_topic: camera/image_raw
    qos_reliability: reliable     # like the detector: a best-effort replay lost frames on a loaded machine
    qos_depth: 30                 # absorbs the catch-up burst after each keyframe
    keyframe_interval: 10         # must equal the detector's
    tracker: csrt                 # the paper's tracker; kcf is ~5x faster
    scale: 0.5                    # track on a half-size frame: keeps up with 10 fps on 2 cores (see README)
    threads: 2                    # update the group trackers of a frame in parallel
    max_misses: 3
    keyframe_wait_timeout: 2.0

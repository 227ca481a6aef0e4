# Parameters for KITTI tracking (1242x375 images from a car-mounted camera), with the paper's settings.
# Load with: grouping_node --ros-args --params-file config/kitti.yaml   (or zone-group group --config ...)
/**/grouping_node:
  ros__parameters:
    method: z-dbscan
    pedestrian_classes: ['Pedestrian', 'person']   # KITTI label type (Person_sitting, Cyclist, DontCare left out); person: detectors
    require_consider: true
    min_visibility: 0.0
    horizon_ratio: 0.5            # paper: foot line above half the image height -> too far away
    eps_ratio: 1.5
    kmeans_k_min: 4
    kmeans_k_max: 8
    zone_kmeans_k_min: 1
    zone_kmeans_k_max: 4
    grid_columns: 6               # paper Table 7: 6 x 4 (columns x rows) best on KITTI-0013
    grid_rows: 4
    zone_gap_ratio: 0.5
    min_zone_dividers: 2
    fixed_zone_dividers: [0.6, 0.7, 0.85]
    image_width: 1242
    image_height: 375

# Detector (zone_group_ros.ros.detector_node). Bags carry the dataset's JPEG/PNG images.
/**/detector_node:
  ros__parameters:
    input_type: compressed        # subscribes camera/image_raw/compressed
    image_topic: camera/image_raw
    qos_reliability: reliable     # replays lose no image (the bag player publishes reliable); best_effort for a
                                  # sensor-data camera driver
    keyframe_interval: 10         # the paper: detect and group on every 10th frame, track in between
    backend: ssdlite              # ssdlite (offline default) | hog | fasterrcnn (the paper's) | ground_truth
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

# Parameters for the synthetic street scenes (zone_group_ros.datasets.synth_scene): MOT-format ground truth (class 1) and
# detector output (COCO person) on the rendered images. The horizon of the synthetic camera is the image centre.
/**/grouping_node:
  ros__parameters:
    method: temporal              # online: track ids, evidence over keyframes, persistent group ids (demo: 4 id
                                  # switches in 320 group-frames against z-dbscan's 14 in 360; README, issue 11)
    pedestrian_classes: ['person', '1']
    require_consider: true
    min_visibility: 0.0
    horizon_ratio: 0.5
    eps_ratio: 1.5
    kmeans_k_min: 4
    kmeans_k_max: 8
    zone_kmeans_k_min: 1
    zone_kmeans_k_max: 4
    grid_columns: 4
    grid_rows: 7
    zone_gap_ratio: 0.5
    min_zone_dividers: 2
    fixed_zone_dividers: [0.6, 0.7, 0.85]
    image_width: 0                # the synthetic sequences carry their size in seqinfo.ini / the messages
    image_height: 0
    temporal_base_method: z-dbscan  # the temporal method's per-keyframe clustering (the paper's best)
    track_ids: associate          # detector output carries no identities
    # Ground positions (zone_group_ros.ros.ground): the synthetic camera is level at eye height 1.5 m over an
    # exactly flat ground, and its K comes with the bag's /camera/camera_info (calib.txt of zone-group synth).
    camera_height: 1.5
    camera_pitch: 0.0
    height_cue: false             # flat ground, known mounting: the foot line is exact
    ground_eps: 1.5               # ground-dbscan: metres

# Detector (zone_group_ros.ros.detector_node): the rendered walkers are simple silhouettes that HOG finds and
# SSDLite does not, so the synthetic scene uses hog (or ground_truth, the oracle). Bags carry JPEG images.
/**/detector_node:
  ros__parameters:
    input_type: compressed        # subscribes camera/image_raw/compressed
    image_topic: camera/image_raw
    qos_reliability: reliable     # replays lose no image (the bag player publishes reliable); best_effort for a
                                  # sensor-data camera driver
    keyframe_interval: 10         # the paper: detect and group on every 10th frame, track in between
    backend: hog                  # ssdlite | hog | fasterrcnn | ground_truth
    score_threshold: -1.0         # negative: the backend's default (hog 0.3)
    max_detections: 1000          # does not cut a crowd (the node default)
    classes: ['person']
    hog_scale: 1.05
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
    tracker: flow                 # median-flow LK: keeps up with 30 fps on 2 cores; csrt is the paper's tracker
    scale: 0.5                    # track on a half-size frame (JPEGs are decoded at half size)
    threads: 1                    # flow tracks every group in one pass (no pool); csrt/kcf/flow-box may use more
    max_misses: 3
    keyframe_wait_timeout: 2.0
    max_latency: 0.0              # replay: hold keyframes back (no frame coasted, group ids kept); 0.1 live
    overload_policy: coast        # late frames get the last known boxes (source COASTED), none is dropped
    buffer_size: 90               # 3 s at 30 fps: late keyframe groups still find their frame
    # Ground positions (zone_group_ros.ros.ground): the synthetic camera is level at eye height 1.5 m over an
    # exactly flat ground, and its K comes with the bag's /camera/camera_info (calib.txt of zone-group synth).
    camera_height: 1.5
    camera_pitch: 0.0
    height_cue: false             # flat ground, known mounting: the foot line is exact


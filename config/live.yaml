# Parameters for a live camera (docs/live.md): a driver publishing raw images (sensor_msgs/Image, bgr8 / rgb8 /
# mono8) best-effort with the sensor-data QoS on camera/image_raw, and its CameraInfo on camera/camera_info.
#   zone-group launch --config config/live.yaml         # runs until Ctrl-C; our nodes get config/fastdds_live.xml
# Raise the kernel's socket-buffer cap once for that profile's 32 MB buffers (raw 1080p frames are 6 MB):
#   sudo sysctl -w net.core.rmem_max=33554432 net.core.wmem_max=33554432
# Topic names are relative: a namespace (ros2 run ... --ros-args -r __ns:=/cam1) moves them with the nodes.
/**/grouping_node:
  ros__parameters:
    method: temporal              # online: track ids, evidence over keyframes, persistent group ids
    temporal_base_method: z-dbscan
    track_ids: associate          # detector output carries no identities
    pedestrian_classes: ['person']
    camera_info_topic: camera/camera_info
    camera_height: 1.5            # metres: set your camera's mounting (or auto_calibrate: true)
    camera_pitch: 0.0

/**/detector_node:
  ros__parameters:
    input_type: raw               # camera/image_raw, sensor_msgs/Image
    image_topic: camera/image_raw
    qos_reliability: best_effort  # every camera driver publishes sensor-data (best-effort) images
    qos_depth: 300                # as the tracker's (below): a starved node loses no frame from the DDS queue
    keyframe_interval: 10         # detect and group every 10th frame (3 a second at 30 fps), track in between
    backend: ssdlite              # the shipped ONNX person detector

/**/tracker_node:
  ros__parameters:
    input_type: raw
    image_topic: camera/image_raw
    qos_reliability: best_effort
    qos_depth: 300                # 10 s at 30 fps: on a loaded machine (load 21 on 2 cores) 960x540 bgr8 was
                                  # answered 100 % with 300, 82.8 % with 100, 70 % with 30 (bench transport);
                                  # memory is only taken while frames wait: up to depth x frame size
    keyframe_interval: 10         # must equal the detector's
    tracker: flow                 # median-flow LK, about 1.5 ms a group a frame: keeps up with 30 fps on 2 cores
    scale: 0.5
    max_latency: 0.1              # the live budget: image -> pedestrian_groups; held frames wait at most 50 ms
    overload_policy: coast        # frames over the budget are published at once with the last boxes (COASTED)
    keyframe_wait_timeout: 2.0
    buffer_size: 90               # 3 s at 30 fps: late keyframe groups still find their frame
    catchup_frames: 0             # late groups re-track every published frame that half the budget pays for
    max_coast_frames: 15          # a group the tracker loses between keyframes is coasted for at most 0.5 s
    max_speed: 4.0                # m/s: faster ground velocities are never marked valid
    camera_info_required: true    # /diagnostics warns while no CameraInfo comes
    camera_info_topic: camera/camera_info
    camera_height: 1.5
    camera_pitch: 0.0

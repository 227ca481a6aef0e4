# Parameters for the synthetic street scenes (zone_group_ros.core.synth): MOT-format ground truth (class 1) and
# detector output (COCO person) on the rendered images. The horizon of the synthetic camera is the image centre.
/grouping_node:
  ros__parameters:
    method: z-dbscan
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

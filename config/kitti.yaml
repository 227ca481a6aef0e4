# Parameters for KITTI tracking (1242x375 images from a car-mounted camera), with the paper's settings.
# Load with: grouping_node --ros-args --params-file config/kitti.yaml   (or zone-group group --config ...)
/grouping_node:
  ros__parameters:
    method: z-dbscan
    pedestrian_classes: ['Pedestrian']   # KITTI label type (Person_sitting, Cyclist, DontCare are left out)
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

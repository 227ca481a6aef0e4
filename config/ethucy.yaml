# Parameters for the ETH/UCY scenes converted by `zone-group ethucy` (overhead surveillance cameras with
# synthesised boxes). The far-away filter assumes a forward-looking camera with the horizon in the image, which
# these views do not have, so it is off.
/**/grouping_node:
  ros__parameters:
    method: z-dbscan
    pedestrian_classes: ['1']
    require_consider: true
    min_visibility: 0.0
    horizon_ratio: 0.0            # off: no horizon in an overhead view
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
    image_width: 0
    image_height: 0

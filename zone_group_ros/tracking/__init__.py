"""Group tracking between keyframes (the paper's Section III.D).

Modules: ``visual`` (single-object visual trackers: OpenCV CSRT / KCF), ``matching`` (stable group ids by optimal
assignment), ``group_tracker`` (the keyframe / hold-back logic, one output per frame), ``overload`` (the tracker
node's latency budget: track, coast or drop), ``draw`` (annotated images).
"""


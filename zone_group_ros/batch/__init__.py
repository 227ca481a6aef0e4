"""Batch runs of the offline evaluation over many inputs, serially or as tasks on Ray (``zone-group batch``).

ROS-free. The parts:

- :mod:`~zone_group_ros.batch.inputs`: what an input is (MOT / ETH-UCY / synthetic sequence folder, KITTI label
  file, rosbag2 bag), glob expansion, and loading an input's boxes and group labels. The only module that imports
  the dataset readers.
- :mod:`~zone_group_ros.batch.settings`: ``--set node.param=v1,v2`` parsing and the sweep grid.
- :mod:`~zone_group_ros.batch.jobs`: :class:`~zone_group_ros.batch.jobs.Job` (one input x one setting) and
  :class:`~zone_group_ros.batch.jobs.BatchOptions` (what every job does).
- :mod:`~zone_group_ros.batch.work`: :func:`~zone_group_ros.batch.work.run_job`, the per-input work (detect,
  group, score), single-threaded, that never raises for a bad input.
- :mod:`~zone_group_ros.batch.runner`: the serial runner and the Ray runner, the per-job result files
  (``DIR/results/<key>.json``, what ``--resume`` reads) and ``DIR/results.json``.
- :mod:`~zone_group_ros.batch.aggregate`: the ``overall`` block (mean, std, min, max per method and setting).
- :mod:`~zone_group_ros.batch.render`: the stdout table and the markdown for ``zone-group report``.
- :mod:`~zone_group_ros.bench.batch`: serial against Ray on 8 synthetic sequences.
"""

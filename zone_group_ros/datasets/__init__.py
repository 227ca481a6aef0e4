"""Where the boxes and images come from: dataset readers and writers by format, the synthetic street scene, the
ETH/UCY adapter and the group-label proposer.

Modules: ``mot`` (MOTChallenge seqinfo.ini, gt/det boxes, sequence folders), ``kitti`` (KITTI tracking labels,
calibration, sequences), ``groups_csv`` (``frame,id,group`` label files), ``sequence`` (``ImageSequence``, frame
ranges, ``WxH`` sizes), ``text`` (the readers' shared UTF-8 / number / box helpers), ``synth_scene`` (scene and
simulation), ``synth_render`` (drawing), ``synth`` (writing a sequence, HOG check), ``ethucy``, ``label_groups``.
"""

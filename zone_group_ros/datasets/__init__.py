"""Where the boxes and images come from: dataset readers (MOTChallenge, KITTI, group labels), the synthetic
street scene, the ETH/UCY adapter and the group-label proposer.

Modules: ``readers``, ``synth_scene`` (scene and simulation), ``synth_render`` (drawing), ``synth`` (writing a
sequence, HOG check), ``ethucy``, ``label_groups``.
"""


"""Benchmarks, one module each, run through ``zone-group bench NAME`` (``zone_group_ros.cli.bench``)."""


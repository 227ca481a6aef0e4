"""Print the full pin set of the running venv (pip-installed distributions only) for requirements.lock."""

import importlib.metadata as md

SKIP = {'pip', 'zone-group-ros', 'zone_group_ros'}


def main() -> None:
    rows = set()
    for dist in md.distributions():
        # ROS wheels also carry egg-info of their inner packages (rclpy, sensor_msgs, ...): not pip-installable.
        if not str(getattr(dist, '_path', '')).endswith('.dist-info'):
            continue
        name = dist.metadata['Name']
        if name.lower() not in SKIP:
            rows.add(f'{name}=={dist.version}')
    print('# Full pin set of the .venv that tools/setup_env.sh builds (used as pip constraints). `make lock` regenerates it.')
    for row in sorted(rows, key=str.lower):
        print(row)


if __name__ == '__main__':
    main()

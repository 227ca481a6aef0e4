"""Property-based tests of every file parser (issue 13): random bytes and mutated valid files.

Invariant: a parser either returns, or raises its documented error (DatasetError for dataset files, ConfigError
for parameter files) whose message names the file; never a UnicodeDecodeError, IndexError, MemoryError or any
other exception. The mutations are the ones a damaged or hand-edited file shows: bit flips, bytes that are not
UTF-8, cut files, deleted and duplicated lines, and numbers replaced by nan, inf, overflowing, negative or empty
values.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from zone_group_ros.datasets import ethucy, groups_csv, kitti, mot
from zone_group_ros.errors import ConfigError, DatasetError
from zone_group_ros.grouping.groups import GroupingParams

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))

VALID: dict[str, tuple[str, bytes]] = {
    'mot': ('gt.txt', b'1,1,100,200,50,120,1,1,0.9\n1,2,300,210,48,118,1,1,1\n2,1,104,200,50,120,0,7,0.5\n'
                      b'3,5,10,20,30,40,0.8,-1,-1,-1\n'),
    'kitti': ('0000.txt', b'0 1 Pedestrian 0 0 -1 100 120 150 300 1.7 0.6 0.8 1 2 10 0\n'
                          b'0 -1 DontCare -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10\n'
                          b'1 1 Pedestrian 0 0 -1 101 120 151 300 1.7 0.6 0.8 1 2 10 0\n'),
    'labels': ('groups.csv', b'frame,id,group\n1,1,0\n1,2,0\n2,1,1\n2,5,1\n'),
    'seqinfo': ('seqinfo.ini', b'[Sequence]\nname=MOT17-02\nimDir=img1\nframeRate=30\nseqLength=600\n'
                               b'imWidth=1920\nimHeight=1080\nimExt=.jpg\n'),
    'calib': ('0000.txt', b'P0: 721.5 0 609.5 0 0 721.5 172.8 0 0 0 1 0\n'
                          b'P2: 721.5 0 609.5 44.8 0 721.5 172.8 0.2 0 0 1 0.003\n'
                          b'R_rect 1 0 0 0 1 0 0 0 1\nTr_velo_cam 0 -1 0 0 0 0 -1 0 1 0 0 -0.3\n'),
    'obsmat': ('obsmat.txt', b'1.0 1.0 3.5 0.0 4.2 0.1 0.0 0.2\n7.0 1.0 3.6 0.0 4.3 0.1 0.0 0.2\n'
                             b'7.0 2.0 8.0 0.0 1.0 -0.1 0.0 0.0\n'),
    'groups': ('groups.txt', b'1 2\n3 4 5\n2 6\n'),
    'vsp': ('annotation.vsp', b'2 - the number of splines\n3 - Num of control points\n10 20 1 0\n11 21 2 0\n'
                              b'12 22 3 0\n2 - Num of control points\n-5 3 1 0\n-6 4 2 0\n'),
    'homography': ('H.txt', b'1.0 0 0\n0 1.0 0\n0 0 1.0\n'),
    'yaml': ('params.yaml', b'/grouping_node:\n  ros__parameters:\n    method: kmeans\n    eps_ratio: 2\n'
                            b'    fixed_zone_dividers: [0.6, 0.7, 0.85]\n/tracker_node:\n  ros__parameters:\n'
                            b'    scale: 0.5\n'),
    'params_file': ('node.yaml', b'/**:\n  ros__parameters:\n    use_sim_time: false\n/grouping_node:\n'
                                 b'  ros__parameters:\n    eps_ratio: 2.0\n    nested:\n      a: [1, 2]\n'),
}


def _params_file(path: Path) -> Any:
    from zone_group_ros.ros.params_file import read_sections  # no rclpy needed

    return read_sections(path)


PARSERS: dict[str, tuple[Callable[[Path], Any], type[Exception]]] = {
    'mot': (mot.read_mot_boxes, DatasetError),
    'kitti': (kitti.read_kitti_boxes, DatasetError),
    'labels': (groups_csv.read_group_labels, DatasetError),
    'seqinfo': (mot.read_seqinfo, DatasetError),
    'calib': (kitti.read_kitti_calib, DatasetError),
    'obsmat': (ethucy.read_obsmat, DatasetError),
    'groups': (ethucy.read_groups, DatasetError),
    'vsp': (ethucy.read_vsp, DatasetError),
    'homography': (ethucy.read_homography, DatasetError),
    'yaml': (GroupingParams.from_yaml, ConfigError),
    'params_file': (_params_file, ConfigError),
}

NUMBERS = [b'nan', b'inf', b'-inf', b'1e400', b'1e308', b'-1e308', b'-1', b'0', b'', b'999999999999999999999',
           b'1e-400', b'0x10', b'1_0', b'\xff', b'\xc3', b'%(x)s', b'"', b'[', b'{', b':', b',,', b'\x00']


@st.composite
def mutated(draw: st.DrawFn, original: bytes) -> bytes:
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 5))):
        kind = draw(st.sampled_from(['flip', 'cut', 'insert', 'number', 'drop_line', 'dup_line']))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == 'flip' and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == 'cut':
            data = data[:at]
        elif kind == 'insert':
            data[at:at] = draw(st.binary(min_size=1, max_size=6) | st.sampled_from(NUMBERS))
        elif kind == 'number':
            # replace one whitespace/comma separated token by a hostile number
            tokens = bytes(data).replace(b',', b' ,').split(b' ')
            if tokens:
                i = draw(st.integers(0, len(tokens) - 1))
                tokens[i] = draw(st.sampled_from(NUMBERS)) + (b'\n' if tokens[i].endswith(b'\n') else b'')
                data = bytearray(b' '.join(tokens).replace(b' ,', b','))
        else:
            lines = bytes(data).split(b'\n')
            i = draw(st.integers(0, len(lines) - 1))
            lines = lines[:i] + lines[i + 1:] if kind == 'drop_line' else lines[:i] + [lines[i]] * 3 + lines[i:]
            data = bytearray(b'\n'.join(lines))
    return bytes(data)


@pytest.fixture(scope='module')
def workdir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix='parsers_fuzz_') as folder:
        yield Path(folder)


def _check(kind: str, data: bytes, workdir: Path) -> None:
    name, _ = VALID[kind]
    parse, error = PARSERS[kind]
    folder = workdir / kind
    folder.mkdir(exist_ok=True)
    path = folder / name
    path.write_bytes(data)
    try:
        parse(path)
    except error as exc:
        assert str(path) in str(exc), f'{type(exc).__name__} does not name the file: {exc}'
        assert '\n' not in str(exc), f'not one line: {exc!r}'


@pytest.mark.parametrize('kind', sorted(VALID))
def test_valid_samples_parse(kind: str, workdir: Path) -> None:
    name, data = VALID[kind]
    path = workdir / f'valid_{name}'
    path.write_bytes(data)
    assert PARSERS[kind][0](path) is not None


@pytest.mark.parametrize('kind', sorted(VALID))
def test_mutated_files_parse_or_raise_the_documented_error(kind: str, workdir: Path) -> None:
    @SETTINGS
    @given(mutated(VALID[kind][1]))
    def check(data: bytes) -> None:
        _check(kind, data, workdir)

    check()


@pytest.mark.parametrize('kind', sorted(VALID))
def test_random_bytes_parse_or_raise_the_documented_error(kind: str, workdir: Path) -> None:
    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.binary(max_size=300))
    def check(data: bytes) -> None:
        _check(kind, data, workdir)

    check()


# --- regressions: one line naming file and line (issue 13 item 7) ------------------------------------------------

# annotation.vsp files carry Latin-1 comments, so read_vsp replaces undecodable bytes on purpose
@pytest.mark.parametrize('kind', sorted(set(VALID) - {'yaml', 'params_file', 'vsp'}))
def test_non_utf8_bytes_name_the_file_and_line(kind: str, workdir: Path) -> None:
    name, data = VALID[kind]
    lines = data.split(b'\n')
    lines[1] = lines[1][:3] + b'\xff\xfe' + lines[1][3:]
    path = workdir / f'latin_{name}'
    path.write_bytes(b'\n'.join(lines))
    with pytest.raises(DatasetError, match=rf'^{path}:2: not UTF-8 text \(byte 0xff in column 4\)$'):
        PARSERS[kind][0](path)


def test_non_utf8_yaml_config_names_the_file_and_line(workdir: Path) -> None:
    path = workdir / 'latin.yaml'
    path.write_bytes(b'/grouping_node:\n  ros__parameters:\n    method: k\xe9means\n')
    with pytest.raises(ConfigError, match=rf'^parameter file {path}, line 3: not UTF-8 text \(byte 0xe9\)$'):
        GroupingParams.from_yaml(path)


def test_misspelled_ros_parameters_is_an_error_not_the_defaults(workdir: Path) -> None:
    path = workdir / 'misspelled.yaml'
    path.write_text('/grouping_node:\n  ros_parameters:\n    method: kmeans\n', encoding='utf-8')
    with pytest.raises(ConfigError, match='has no ros__parameters mapping'):
        GroupingParams.from_yaml(path)


def test_overflowing_boxes_fail_at_read_time_with_file_and_line(workdir: Path) -> None:
    """Issue 13 item 1 at the CLI's door: each field finite, y + h = inf."""
    path = workdir / 'overflow.txt'
    path.write_text('1,1,10,20,30,40,1,1,1\n1,2,100,1e308,10,1e308,1,1,1\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=rf'^{path}:2: box y 1e\+308 is beyond \+-2\*\*52 px$'):
        mot.read_mot_boxes(path)
    path.write_text('1,1,10,20,30,40,1,1,1\n1,2,100,3e15,10,3e15,1,1,1\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=rf'^{path}:2: box y \+ height 6e\+15 is beyond \+-2\*\*52 px$'):
        mot.read_mot_boxes(path)
    kitti_file = workdir / 'overflow_kitti.txt'
    kitti_file.write_text('0 1 Pedestrian 0 0 -1 -1.7e308 120 1.7e308 300 1.7 0.6 0.8 1 2 10 0\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=rf'^{kitti_file}:1: box width is inf$'):
        kitti.read_kitti_boxes(kitti_file)


def test_seqinfo_percent_and_infinite_values(workdir: Path) -> None:
    path = workdir / 'pct' / 'seqinfo.ini'
    path.parent.mkdir()
    path.write_text('[Sequence]\nname=100%(x)s\nframeRate=30\nseqLength=600\nimWidth=inf\nimHeight=1080\n',
                    encoding='utf-8')
    with pytest.raises(DatasetError, match=r"imWidth='inf' is not a number"):
        mot.read_seqinfo(path)
    path.write_text('[Sequence]\nname=100%(x)s\nframeRate=30\nseqLength=600\nimWidth=1920\nimHeight=1080\n',
                    encoding='utf-8')
    assert mot.read_seqinfo(path).name == '100%(x)s'

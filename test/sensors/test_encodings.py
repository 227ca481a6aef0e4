"""The camera encodings beyond BGR / grey (issue 19 item 6): packed YUV 4:2:2 (ROS ``yuv422`` is UYVY,
``yuv422_yuy2`` YUYV), the four 8-bit Bayer mosaics, and 16-bit grey (``mono16``, ``16UC1``), each decoded to
the BGR image it encodes; anything else is refused with one line naming the encoding."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ImageDecodeError
from zone_group_ros.sensors.images import decode_raw

#: channel of each Bayer pattern letter in a BGR image
_CHANNEL = {'B': 0, 'G': 1, 'R': 2}


def mosaic(bgr: np.ndarray, pattern: str) -> np.ndarray:
    """The Bayer mosaic a camera with ``pattern`` (e.g. 'RGGB': row 0 R G, row 1 G B) records of ``bgr``."""
    out = np.zeros(bgr.shape[:2], dtype=np.uint8)
    for (dy, dx), colour in zip(((0, 0), (0, 1), (1, 0), (1, 1)), pattern):
        out[dy::2, dx::2] = bgr[dy::2, dx::2, _CHANNEL[colour]]
    return out


@pytest.mark.parametrize('pattern', ['RGGB', 'BGGR', 'GBRG', 'GRBG'])
def test_bayer_mosaics_decode_to_their_colour(pattern: str) -> None:
    bgr = np.zeros((12, 16, 3), dtype=np.uint8)
    bgr[:] = (30, 100, 200)  # B, G, R: a different value per channel, so a wrong pattern shows
    data = mosaic(bgr, pattern).tobytes()
    out = decode_raw(data, f'bayer_{pattern.lower()}8', 16, 12, 16)
    assert out.shape == (12, 16, 3)
    np.testing.assert_array_equal(out[2:-2, 2:-2], bgr[2:-2, 2:-2])


def yuv422(y: np.ndarray, u: np.ndarray, v: np.ndarray, order: str) -> bytes:
    """Packed 4:2:2 bytes of planes y (H, W) and u, v (H, W/2), in 'UYVY' or 'YUYV' order."""
    h, w = y.shape
    out = np.zeros((h, w // 2, 4), dtype=np.uint8)
    planes = {'Y0': y[:, 0::2], 'Y1': y[:, 1::2], 'U': u, 'V': v}
    names = ['U', 'Y0', 'V', 'Y1'] if order == 'UYVY' else ['Y0', 'U', 'Y1', 'V']
    for i, name in enumerate(names):
        out[:, :, i] = planes[name]
    return out.tobytes()


@pytest.mark.parametrize(('encoding', 'order'), [('yuv422', 'UYVY'), ('uyvy', 'UYVY'),
                                                 ('yuv422_yuy2', 'YUYV'), ('yuyv', 'YUYV')])
def test_yuv422_decodes_grey_and_colour(encoding: str, order: str) -> None:
    y = np.tile(np.arange(16, dtype=np.uint8) * 10 + 40, (4, 1))
    grey = np.full((4, 8), 128, dtype=np.uint8)
    out = decode_raw(yuv422(y, grey, grey, order), encoding, 16, 4, 32)
    # U = V = 128: no colour, each channel close to the luma (video range: 1.164 (Y - 16))
    expected = np.clip(1.164 * (y.astype(float) - 16), 0, 255)
    for c in range(3):
        assert np.abs(out[:, :, c] - expected).max() <= 2
    # V high: red; U high: blue
    red = decode_raw(yuv422(np.full((2, 4), 100, np.uint8), np.full((2, 2), 128, np.uint8),
                            np.full((2, 2), 220, np.uint8), order), encoding, 4, 2, 8)
    blue = decode_raw(yuv422(np.full((2, 4), 100, np.uint8), np.full((2, 2), 220, np.uint8),
                             np.full((2, 2), 128, np.uint8), order), encoding, 4, 2, 8)
    assert red[0, 0, 2] > red[0, 0, 0] + 100 and blue[0, 0, 0] > blue[0, 0, 2] + 100


@pytest.mark.parametrize('encoding', ['mono16', '16UC1'])
@pytest.mark.parametrize('bigendian', [False, True])
def test_16_bit_grey_keeps_the_high_byte(encoding: str, bigendian: bool) -> None:
    values = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 5000)
    data = values.astype('>u2' if bigendian else '<u2').tobytes()
    out = decode_raw(data, encoding, 4, 3, 8, is_bigendian=bigendian)
    for c in range(3):
        np.testing.assert_array_equal(out[:, :, c], (values >> 8).astype(np.uint8))


def test_converted_before_resizing() -> None:
    """A scaled decode converts first (resizing the packed bytes would mix U with Y, or R with G)."""
    bgr = np.zeros((40, 40, 3), dtype=np.uint8)
    bgr[:] = (30, 100, 200)
    out = decode_raw(mosaic(bgr, 'RGGB').tobytes(), 'bayer_rggb8', 40, 40, 40, scale=0.5)
    assert out.shape == (20, 20, 3)
    np.testing.assert_array_equal(out[3:-3, 3:-3], bgr[:14, :14])
    grey = np.full((4, 8), 128, dtype=np.uint8)
    small = decode_raw(yuv422(np.full((4, 16), 120, np.uint8), grey, grey, 'UYVY'), 'yuv422', 16, 4, 32, scale=0.5)
    assert small.shape == (2, 8, 3) and np.ptp(small) <= 1


@pytest.mark.parametrize(('args', 'reason'), [
    (('yuv422', 3, 2, 6), 'yuv422 needs an even width'),
    (('bayer_rggb8', 1, 5, 1), 'bayer_rggb8 needs at least 2x2 pixels'),
    (('nv12', 4, 4, 4), "unsupported encoding 'nv12'"),
    (('32FC1', 2, 2, 8), "unsupported encoding '32FC1'"),
    (('bgr8', 1 << 15, 1 << 14, 3 << 15), 'is more than'),
])
def test_refused_with_one_line(args: tuple[str, int, int, int], reason: str) -> None:
    encoding, width, height, step = args
    with pytest.raises(ImageDecodeError, match=reason):
        decode_raw(b'\0' * 16, encoding, width, height, step)


@settings(max_examples=150, deadline=None)
@given(encoding=st.sampled_from(['yuv422', 'yuv422_yuy2', 'bayer_rggb8', 'bayer_gbrg8', 'mono16', '16UC1', 'x']),
       width=st.integers(-2, 9), height=st.integers(-2, 9), pad=st.integers(0, 3), extra=st.integers(-2, 2),
       scale=st.sampled_from([1.0, 0.5, 0.25]))
def test_any_header_decodes_or_is_one_error(encoding: str, width: int, height: int, pad: int, extra: int,
                                            scale: float) -> None:
    bytes_per_pixel = 2 if encoding in ('yuv422', 'yuv422_yuy2', 'mono16', '16UC1') else 1
    step = max(width, 0) * bytes_per_pixel + pad
    data = bytes(range(256)) * 2
    data = data[:max(0, step * max(height, 0) + extra)]
    try:
        out = decode_raw(data, encoding, width, height, step, scale=scale)
    except ImageDecodeError:
        return
    assert out.ndim == 3 and out.shape[2] == 3 and out.dtype == np.uint8
    assert out.shape[0] >= 1 and out.shape[1] >= 1

"""Tests of zone_group_ros.sensors.images and the image conversions in zone_group_ros.ros.conversions."""

from __future__ import annotations

import re
from array import array

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ImageDecodeError, ZoneGroupError
from zone_group_ros.sensors.images import (
    SUPPORTED_ENCODINGS,
    check_compressed,
    check_raw,
    decode_compressed,
    decode_raw,
    encode_compressed,
)


def _bgr(height: int = 4, width: int = 5) -> np.ndarray:
    """A small BGR image with distinct channel values per pixel."""
    rng = np.random.default_rng(7)
    return rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)


def test_error_class_is_a_zone_group_error() -> None:
    assert issubclass(ImageDecodeError, ZoneGroupError)
    assert issubclass(ImageDecodeError, ValueError)


def test_supported_encodings() -> None:
    assert SUPPORTED_ENCODINGS == ('16UC1', '8UC1', '8UC3', '8UC4', 'bayer_bggr8', 'bayer_gbrg8', 'bayer_grbg8',
                                   'bayer_rggb8', 'bgr8', 'bgra8', 'mono16', 'mono8', 'rgb8', 'rgba8', 'uyvy',
                                   'yuv422', 'yuv422_yuy2', 'yuyv')


def test_bgr8_round_trip_owns_memory() -> None:
    bgr = _bgr()
    data = bgr.tobytes()
    out = decode_raw(data, 'bgr8', 5, 4, 15)
    assert out.shape == (4, 5, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out, bgr)
    assert out.flags.c_contiguous and out.flags.owndata and out.flags.writeable


def test_rgb8_is_swapped() -> None:
    bgr = _bgr()
    out = decode_raw(bgr[:, :, ::-1].tobytes(), 'rgb8', 5, 4, 15)
    np.testing.assert_array_equal(out, bgr)


def test_mono8_is_expanded() -> None:
    grey = np.arange(20, dtype=np.uint8).reshape(4, 5)
    out = decode_raw(array('B', grey.tobytes()), 'mono8', 5, 4, 5)
    assert out.shape == (4, 5, 3)
    for c in range(3):
        np.testing.assert_array_equal(out[:, :, c], grey)


def test_bgra8_and_rgba8_drop_alpha() -> None:
    bgr = _bgr()
    alpha = np.full((4, 5, 1), 77, dtype=np.uint8)
    np.testing.assert_array_equal(decode_raw(np.concatenate([bgr, alpha], 2).tobytes(), 'bgra8', 5, 4, 20), bgr)
    rgba = np.concatenate([bgr[:, :, ::-1], alpha], 2)
    np.testing.assert_array_equal(decode_raw(memoryview(rgba.tobytes()), 'rgba8', 5, 4, 20), bgr)


def test_mono16_keeps_high_byte_in_either_byte_order() -> None:
    grey16 = (np.arange(20, dtype=np.uint16) * 3000).reshape(4, 5)
    expected = (grey16 >> 8).astype(np.uint8)
    little = decode_raw(grey16.astype('<u2').tobytes(), 'mono16', 5, 4, 10)
    big = decode_raw(grey16.astype('>u2').tobytes(), 'mono16', 5, 4, 10, is_bigendian=True)
    np.testing.assert_array_equal(little[:, :, 0], expected)
    np.testing.assert_array_equal(big[:, :, 2], expected)


def test_row_padding_is_dropped() -> None:
    bgr = _bgr()
    padded = np.zeros((4, 20), dtype=np.uint8)
    padded[:, :15] = bgr.reshape(4, 15)
    padded[:, 15:] = 255
    np.testing.assert_array_equal(decode_raw(padded.tobytes(), 'bgr8', 5, 4, 20), bgr)


def test_list_payload_is_accepted() -> None:
    out = decode_raw([10, 20, 30, 40, 50, 60], 'rgb8', 2, 1, 6)
    np.testing.assert_array_equal(out, np.array([[[30, 20, 10], [60, 50, 40]]], dtype=np.uint8))


def test_unknown_encoding() -> None:
    with pytest.raises(ImageDecodeError, match=r"^unsupported encoding 'nv12' \(supported: 16UC1, 8UC1, 8UC3, "
                                               r'8UC4, bayer_bggr8, .*, yuv422_yuy2, yuyv\)$'):
        decode_raw(b'\0' * 40, 'nv12', 5, 4, 10)


def test_empty_encoding() -> None:
    with pytest.raises(ImageDecodeError, match=r"^unsupported encoding '' \(supported: "):
        decode_raw(b'', '', 5, 4, 15)


def test_wrong_data_length() -> None:
    with pytest.raises(ImageDecodeError, match=r'^data length 100 does not match step 30 x height 4 = 120$'):
        decode_raw(b'\0' * 100, 'bgr8', 10, 4, 30)


def test_too_long_data() -> None:
    with pytest.raises(ImageDecodeError, match=r'^data length 121 does not match step 30 x height 4 = 120$'):
        decode_raw(b'\0' * 121, 'bgr8', 10, 4, 30)


def test_step_shorter_than_a_row() -> None:
    with pytest.raises(ImageDecodeError, match=r'^step 29 is less than width 10 x 3 bytes per pixel = 30$'):
        decode_raw(b'\0' * 116, 'bgr8', 10, 4, 29)


def test_non_positive_size() -> None:
    with pytest.raises(ImageDecodeError, match=r'^image size 0x4 is not positive$'):
        decode_raw(b'', 'mono8', 0, 4, 0)


def test_jpeg_and_png_decode() -> None:
    bgr = np.zeros((32, 48, 3), dtype=np.uint8)
    bgr[:, :24] = (255, 0, 0)  # blue left half
    bgr[:, 24:] = (0, 0, 255)  # red right half
    png = decode_compressed(encode_compressed(bgr, 'png'), 'png')
    np.testing.assert_array_equal(png, bgr)
    jpeg = decode_compressed(array('B', encode_compressed(bgr, 'jpeg', quality=95)), 'jpeg')
    assert jpeg.shape == (32, 48, 3)
    # JPEG is lossy and blurs the colour edge; away from it the colours survive.
    assert np.abs(jpeg[:, :16].astype(int) - bgr[:, :16].astype(int)).max() < 10
    assert np.abs(jpeg[:, 32:].astype(int) - bgr[:, 32:].astype(int)).max() < 10


def test_compressed_grey_png_is_expanded() -> None:
    grey = np.full((6, 7), 99, dtype=np.uint8)
    out = decode_compressed(encode_compressed(grey, 'png'))
    assert out.shape == (6, 7, 3)
    assert int(out[0, 0, 1]) == 99


def test_compressed_rgb8_payload_is_swapped() -> None:
    bgr = np.zeros((4, 4, 3), dtype=np.uint8)
    bgr[..., 0] = 200
    out = decode_compressed(encode_compressed(bgr, 'png'), 'rgb8; png compressed rgb8')
    assert out[0, 0].tolist() == [0, 0, 200]


def test_undecodable_jpeg() -> None:
    with pytest.raises(ImageDecodeError, match=r"^cannot decode compressed image \(format 'jpeg', 9 bytes\)$"):
        decode_compressed(b'not a jpg', 'jpeg')


def test_truncated_jpeg_header() -> None:
    data = encode_compressed(_bgr(16, 16), 'jpeg')[:20]
    with pytest.raises(ImageDecodeError, match=r"^cannot decode compressed image \(format 'jpeg', 20 bytes\)$"):
        decode_compressed(data, 'jpeg')


def test_empty_compressed() -> None:
    with pytest.raises(ImageDecodeError, match=r'^compressed image data is empty$'):
        decode_compressed(b'', 'jpeg')


def test_compressed_depth_rejected() -> None:
    with pytest.raises(ImageDecodeError,
                       match=r"^compressedDepth images are not supported \(format '16UC1; compressedDepth'\)$"):
        decode_compressed(b'\x00' * 20, '16UC1; compressedDepth')


def test_encode_unknown_format() -> None:
    with pytest.raises(ImageDecodeError, match=r"^unsupported compressed format 'webp' \(supported: jpeg, png\)$"):
        encode_compressed(_bgr(), 'webp')


def test_image_msg_round_trip() -> None:
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import CompressedImage, Image
    from std_msgs.msg import Header

    from zone_group_ros.ros.conversions import image_from_msg, image_to_msg

    bgr = _bgr(6, 9)
    header = Header(stamp=Time(sec=12, nanosec=345), frame_id='camera')
    msg = image_to_msg(bgr, header)
    assert isinstance(msg, Image)
    assert (msg.width, msg.height, msg.step, msg.encoding) == (9, 6, 27, 'bgr8')
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 345 and msg.header.frame_id == 'camera'
    np.testing.assert_array_equal(image_from_msg(msg), bgr)

    compressed = CompressedImage(header=header, format='png')
    compressed.data = encode_compressed(bgr, 'png')
    np.testing.assert_array_equal(image_from_msg(compressed), bgr)

    bad = Image(header=header, width=9, height=6, step=27, encoding='bgr8')
    bad.data = b'\0' * 10
    with pytest.raises(ImageDecodeError, match=r'^data length 10 does not match step 27 x height 6 = 162$'):
        image_from_msg(bad)


def test_image_to_msg_rejects_grey() -> None:
    from std_msgs.msg import Header

    from zone_group_ros.ros.conversions import image_to_msg

    with pytest.raises(ValueError, match=r'^expected an \(H, W, 3\) uint8 BGR array, got shape \(4, 5\) dtype uint8$'):
        image_to_msg(np.zeros((4, 5), np.uint8), Header())


@settings(max_examples=60, deadline=None)
@given(width=st.integers(-2, 12), height=st.integers(-2, 12), extra_step=st.integers(-3, 3),
       cut=st.integers(-2, 2), encoding=st.sampled_from(['bgr8', 'rgb8', 'mono8', 'mono16', 'yuv422',
                                                         'bayer_rggb8', 'nv12', '']))
def test_check_raw_refuses_exactly_what_decode_raw_refuses(width: int, height: int, extra_step: int, cut: int,
                                                           encoding: str) -> None:
    """The detector node counts a non-keyframe after check_raw only: it must agree with decode_raw."""
    bpp = {'bgr8': 3, 'rgb8': 3, 'mono8': 1, 'mono16': 2, 'yuv422': 2, 'bayer_rggb8': 1}.get(encoding, 1)
    step = max(0, width) * bpp + extra_step
    data = bytes(max(0, step * max(0, height) + cut))
    try:
        decoded = decode_raw(data, encoding, width, height, step)
    except ImageDecodeError as exc:
        with pytest.raises(ImageDecodeError, match=re.escape(str(exc))):
            check_raw(data, encoding, width, height, step)
    else:  # and the size it gives is the decoded image's (the detector's keyframes of array backends use it)
        assert check_raw(data, encoding, width, height, step) == (decoded.shape[1], decoded.shape[0])


@settings(max_examples=60, deadline=None)
@given(cut=st.integers(0, 400), flip=st.integers(0, 399), fmt=st.sampled_from(['jpeg', 'png', 'rgb8; compressedDepth']))
def test_check_compressed_passes_what_decodes_and_refuses_what_has_no_sane_header(cut: int, flip: int,
                                                                                 fmt: str) -> None:
    """A payload that decodes always passes check_compressed; one that check_compressed refuses never decodes."""
    image = encode_compressed(_bgr(16, 24), 'png' if fmt == 'png' else 'jpeg')
    data = bytearray(image[:len(image) - cut] if cut < len(image) else b'')
    if data:
        data[flip % len(data)] ^= 0xFF
    try:
        decoded = decode_compressed(bytes(data), fmt)
        decodes = True
    except ImageDecodeError:
        decodes = False
    try:
        size = check_compressed(bytes(data), fmt)
        passes = True
    except ImageDecodeError:
        passes = False
    assert passes or not decodes
    if decodes:  # the size from the header is the decoded image's
        assert size == (decoded.shape[1], decoded.shape[0])

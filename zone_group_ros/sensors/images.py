"""Decode camera image payloads (the fields of sensor_msgs/Image and CompressedImage) into BGR arrays.

ROS-free: the functions take the message *fields*, so the core, the CLI and the nodes share them and
``zone_group_ros.ros.conversions.image_from_msg`` only unpacks a message. There is no cv_bridge here; this is the
small subset of it that the detector and the tracker need. Every result is an ``(H, W, 3)`` ``uint8`` BGR array
that owns its memory (a message buffer may be reused after the callback returns).
"""

from __future__ import annotations

import os
from array import array
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ImageDecodeError

ImageBytes = bytes | bytearray | memoryview | array

# encoding -> (channels, bytes per channel, cv2 conversion to BGR or None when already BGR). Packed YUV 4:2:2 has
# 2 bytes per pixel (channels 2); a Bayer mosaic 1. ROS's ``yuv422`` is UYVY (sensor_msgs image_encodings.h); the
# Bayer codes are cv_bridge's (OpenCV names a pattern by the second row's first two pixels: RGGB is BayerBG).
_RAW_ENCODINGS: Final[dict[str, tuple[int, int, int | None]]] = {
    'bgr8': (3, 1, None),
    '8UC3': (3, 1, None),
    'rgb8': (3, 1, cv2.COLOR_RGB2BGR),
    'mono8': (1, 1, cv2.COLOR_GRAY2BGR),
    '8UC1': (1, 1, cv2.COLOR_GRAY2BGR),
    'bgra8': (4, 1, cv2.COLOR_BGRA2BGR),
    '8UC4': (4, 1, cv2.COLOR_BGRA2BGR),
    'rgba8': (4, 1, cv2.COLOR_RGBA2BGR),
    'mono16': (1, 2, cv2.COLOR_GRAY2BGR),
    '16UC1': (1, 2, cv2.COLOR_GRAY2BGR),
    'yuv422': (2, 1, cv2.COLOR_YUV2BGR_UYVY),
    'uyvy': (2, 1, cv2.COLOR_YUV2BGR_UYVY),
    'yuv422_yuy2': (2, 1, cv2.COLOR_YUV2BGR_YUY2),
    'yuyv': (2, 1, cv2.COLOR_YUV2BGR_YUY2),
    'bayer_rggb8': (1, 1, cv2.COLOR_BayerBG2BGR),
    'bayer_bggr8': (1, 1, cv2.COLOR_BayerRG2BGR),
    'bayer_gbrg8': (1, 1, cv2.COLOR_BayerGR2BGR),
    'bayer_grbg8': (1, 1, cv2.COLOR_BayerGB2BGR),
}
#: Encodings whose pixels must be converted before a resize (neighbouring bytes are different colours).
_CONVERT_FIRST: Final[frozenset[str]] = frozenset(
    e for e, (channels, _, _) in _RAW_ENCODINGS.items() if channels == 2 or e.startswith('bayer_'))

SUPPORTED_ENCODINGS: Final[tuple[str, ...]] = tuple(sorted(_RAW_ENCODINGS))

#: largest image decoded (pixels); a header that declares more is refused before OpenCV allocates it
MAX_PIXELS: Final[int] = 1 << 28
#: reduction factor -> OpenCV's reduced-size JPEG decode flag (the IDCT is done at 1/N: cheaper than decode + resize)
_REDUCED: Final[dict[int, int]] = {1: cv2.IMREAD_COLOR, 2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4,
                                   8: cv2.IMREAD_REDUCED_COLOR_8}
_SOF_MARKERS: Final[frozenset[int]] = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def _as_uint8(data: ImageBytes | list[int]) -> NDArray[np.uint8]:
    """View (or, for a list, copy) the payload as a flat uint8 array."""
    if isinstance(data, list):
        return np.asarray(data, dtype=np.uint8)
    return np.frombuffer(data, dtype=np.uint8)


def decode_raw(data: ImageBytes, encoding: str, width: int, height: int, step: int,
               is_bigendian: bool = False, scale: float = 1.0) -> NDArray[np.uint8]:
    """Decode the fields of a sensor_msgs/Image into an ``(height, width, 3)`` uint8 BGR array.

    Parameters
    ----------
    data
        The pixel bytes (``msg.data``: rclpy gives an ``array.array('B')``).
    encoding
        One of ``SUPPORTED_ENCODINGS``: bgr8, rgb8, mono8, bgra8, rgba8 (and the 8UC1/8UC3/8UC4 aliases), mono16
        and 16UC1 (to 8 bits by the high byte), yuv422 (UYVY; alias uyvy) and yuv422_yuy2 (alias yuyv), and the
        8-bit Bayer mosaics bayer_rggb8, bayer_bggr8, bayer_gbrg8, bayer_grbg8 (demosaiced by OpenCV).
    width, height
        Image size in pixels.
    step
        Row length in bytes; may exceed ``width`` x bytes per pixel (row padding, which is dropped).
    is_bigendian
        Byte order of 16-bit encodings (mono16 / 16UC1 are scaled to 8 bits by keeping the high byte).
    scale
        Resize by this factor (0 < scale <= 1, INTER_AREA) straight from the message buffer: one pass, no full-size
        copy (the tracker's path).

    Returns
    -------
    numpy.ndarray
        A contiguous ``(height, width, 3)`` uint8 BGR array that owns its memory.

    Raises
    ------
    ImageDecodeError
        On an unsupported encoding, a non-positive size (or more than MAX_PIXELS), a step shorter than a row,
        a data length other than ``step * height``, an odd width for YUV 4:2:2, or a Bayer image under 2x2.
    """
    channels, depth, conversion, row_bytes, flat = _raw_layout(data, encoding, width, height, step)
    rows = flat.reshape(height, step)[:, :row_bytes]
    if depth == 2:
        # mono16 -> 8 bits: keep the most significant byte of each pixel.
        high = 0 if is_bigendian else 1
        pixels = rows.reshape(height, width, 2)[:, :, high]
    else:
        pixels = rows.reshape(height, width, channels) if channels > 1 else rows.reshape(height, width)
    if encoding in _CONVERT_FIRST and conversion is not None:
        pixels = cv2.cvtColor(np.ascontiguousarray(pixels), conversion)  # type: ignore[assignment]
        conversion = None
    if scale < 1.0:
        size = (max(1, int(round(width * scale))), max(1, int(round(height * scale))))
        small = cv2.resize(pixels, size, interpolation=cv2.INTER_AREA)  # reads the view, writes a new array
        if conversion is None:
            return small  # type: ignore[return-value]
        return cv2.cvtColor(small if small.ndim == 3 or channels > 1 else small.reshape(size[1], size[0]),
                            conversion)  # type: ignore[return-value]
    if conversion is None:
        return np.array(pixels, dtype=np.uint8, order='C', copy=True)
    return cv2.cvtColor(np.ascontiguousarray(pixels), conversion)  # type: ignore[return-value]


def check_raw(data: ImageBytes, encoding: str, width: int, height: int, step: int) -> tuple[int, int]:
    """The checks of :func:`decode_raw` without the conversion (a frame that is counted but not used); returns
    the image's (width, height).

    Raises
    ------
    ImageDecodeError
        Where :func:`decode_raw` would.
    """
    _raw_layout(data, encoding, width, height, step)
    return int(width), int(height)


def _raw_layout(data: ImageBytes, encoding: str, width: int, height: int, step: int
                ) -> tuple[int, int, int | None, int, NDArray[np.uint8]]:
    """Validate a raw image's fields: (channels, bytes per channel, OpenCV conversion, row bytes, flat data)."""
    if encoding not in _RAW_ENCODINGS:
        raise ImageDecodeError(
            f"unsupported encoding {encoding[:40]!r} (supported: {', '.join(SUPPORTED_ENCODINGS)})")
    if width <= 0 or height <= 0:
        raise ImageDecodeError(f'image size {width}x{height} is not positive')
    if width * height > MAX_PIXELS:
        raise ImageDecodeError(f'image size {width}x{height} is more than {MAX_PIXELS} pixels')
    channels, depth, conversion = _RAW_ENCODINGS[encoding]
    if channels == 2 and width % 2:
        raise ImageDecodeError(f'{encoding} needs an even width (two pixels share their U and V), got {width}')
    if encoding.startswith('bayer_') and (width < 2 or height < 2):
        raise ImageDecodeError(f'{encoding} needs at least 2x2 pixels, got {width}x{height}')
    row_bytes = width * channels * depth
    if step < row_bytes:
        raise ImageDecodeError(
            f'step {step} is less than width {width} x {channels * depth} bytes per pixel = {row_bytes}')
    flat = _as_uint8(data)
    if flat.size != step * height:
        raise ImageDecodeError(f'data length {flat.size} does not match step {step} x height {height} = '
                               f'{step * height}')
    return channels, depth, conversion, row_bytes, flat


def jpeg_size(data: ImageBytes) -> tuple[int, int] | None:
    """(width, height) from a JPEG's frame header (SOFn), or None when ``data`` is not a JPEG or has none.

    Hand-written on purpose: OpenCV reads the size only by decoding, and no installed library reads a JPEG
    header from memory without decoding it; the marker walk is a few lines (ITU T.81, B.1.1).
    """
    buf = _as_uint8(data).data  # a memoryview of the bytes
    n = len(buf)
    if n < 4 or buf[0] != 0xFF or buf[1] != 0xD8:
        return None
    i = 2
    while i + 4 <= n:
        if buf[i] != 0xFF:
            return None
        marker = buf[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # no length field
            i += 2
            continue
        length = (buf[i + 2] << 8) | buf[i + 3]
        if marker in _SOF_MARKERS:
            if i + 9 > n:
                return None
            return (buf[i + 7] << 8) | buf[i + 8], (buf[i + 5] << 8) | buf[i + 6]
        if marker == 0xDA or length < 2:  # start of scan before a frame header, or a broken length
            return None
        i += 2 + length
    return None


def reduction_for_scale(scale: float) -> int:
    """The largest JPEG reduced-decode factor N (1, 2, 4 or 8) with N x scale <= 1 (the tracking scale)."""
    return max(n for n in _REDUCED if n * scale <= 1.0 + 1e-9) if scale > 0 else 1


def decode_compressed_reduced(data: ImageBytes, format: str = '', reduce: int = 1  # noqa: A002
                              ) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """Decode a CompressedImage payload at 1/``reduce`` of its size where the codec allows (JPEG).

    Returns
    -------
    (image, (width, height))
        The decoded BGR array (smaller than the camera image when a JPEG was decoded reduced) and the size of
        the full image, which boxes refer to. Other formats (PNG) are decoded full size.

    Raises
    ------
    ImageDecodeError
        As :func:`decode_compressed`; also on a reduction other than 1, 2, 4 or 8.
    """
    if reduce not in _REDUCED:
        raise ImageDecodeError(f'reduced decode factor must be 1, 2, 4 or 8, got {reduce}')
    size = jpeg_size(data) if reduce > 1 else None
    if size is None:
        image = decode_compressed(data, format)
        return image, (int(image.shape[1]), int(image.shape[0]))
    return _decode(data, format, _REDUCED[reduce], size), size


def decode_compressed(data: ImageBytes, format: str = '') -> NDArray[np.uint8]:  # noqa: A002 (the msg field)
    """Decode the fields of a sensor_msgs/CompressedImage (JPEG, PNG, ...) into a uint8 BGR array.

    Parameters
    ----------
    data
        The compressed bytes (``msg.data``).
    format
        ``msg.format``, e.g. ``'jpeg'``, ``'png'`` or image_transport's ``'rgb8; jpeg compressed bgr8'``. OpenCV
        detects the codec from the bytes; the format only matters when it says the payload holds rgb8 channels
        (``'... compressed rgb8'``), which are then swapped, or that it is a ``compressedDepth`` image.

    Returns
    -------
    numpy.ndarray
        An ``(H, W, 3)`` uint8 BGR array (grey images are expanded to three channels).

    Raises
    ------
    ImageDecodeError
        When the data is empty, is a compressedDepth payload, or OpenCV cannot decode it.
    """
    return _decode(data, format, cv2.IMREAD_COLOR, None)


def _decode(data: ImageBytes, format: str, flag: int, size: tuple[int, int] | None  # noqa: A002
            ) -> NDArray[np.uint8]:
    """cv2.imdecode with ``flag``, every failure an ImageDecodeError; ``size``: the JPEG's, when known."""
    if 'compressedDepth' in format:
        raise ImageDecodeError(f"compressedDepth images are not supported (format '{format}')")
    flat = _as_uint8(data)
    if flat.size == 0:
        raise ImageDecodeError('compressed image data is empty')
    size = size if size is not None else jpeg_size(flat.data)
    if size is not None and (size[0] < 1 or size[1] < 1 or size[0] * size[1] > MAX_PIXELS):
        raise ImageDecodeError(f'compressed image declares {size[0]}x{size[1]} pixels (at most {MAX_PIXELS} '
                               f'and at least 1x1 are decoded)')
    try:  # OpenCV raises (not returns None) on some corrupt payloads, e.g. a header declaring a huge image
        bgr = cv2.imdecode(flat, flag)
    except cv2.error as exc:
        raise ImageDecodeError(f"cannot decode compressed image (format '{format}', {flat.size} bytes): "
                               f"{str(exc).strip().splitlines()[-1]}") from None
    if bgr is None or bgr.size == 0:
        raise ImageDecodeError(f"cannot decode compressed image (format '{format}', {flat.size} bytes)")
    if bgr.ndim == 2:
        bgr = cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
    if format.replace(' ', '').endswith('compressedrgb8'):
        bgr = cv2.cvtColor(bgr, cv2.COLOR_RGB2BGR, dst=bgr)
    return bgr  # type: ignore[return-value]


def check_compressed(data: ImageBytes, format: str = '') -> tuple[int, int]:  # noqa: A002 (the msg field)
    """The cheap part of :func:`decode_compressed`'s checks, for a frame that is counted but not used: a JPEG
    whose frame header reads and declares a sane size passes without being decoded (a corrupt body then passes
    too); anything else is decoded, so that it fails exactly as :func:`decode_compressed` would. Returns the
    image's (width, height).

    Raises
    ------
    ImageDecodeError
        As :func:`decode_compressed`.
    """
    size = jpeg_size(data) if 'compressedDepth' not in format else None
    if size is None or size[0] < 1 or size[1] < 1 or size[0] * size[1] > MAX_PIXELS:
        image = decode_compressed(data, format)
        return int(image.shape[1]), int(image.shape[0])
    return size


def encode_compressed(bgr: NDArray[np.uint8], format: str = 'jpeg', quality: int = 90) -> bytes:  # noqa: A002
    """Encode a BGR array as JPEG or PNG bytes (the inverse of :func:`decode_compressed`, for tests and tools).

    Raises
    ------
    ImageDecodeError
        On a format other than jpeg/jpg/png, or when OpenCV fails to encode.
    """
    ext = {'jpeg': '.jpg', 'jpg': '.jpg', 'png': '.png'}.get(format.lower())
    if ext is None:
        raise ImageDecodeError(f"unsupported compressed format '{format}' (supported: jpeg, png)")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)] if ext == '.jpg' else []
    ok, buf = cv2.imencode(ext, bgr, params)
    if not ok:
        raise ImageDecodeError(f"cannot encode image as '{format}'")
    return buf.tobytes()


def read_bgr(path: str | os.PathLike[str]) -> NDArray[np.uint8] | None:
    """``cv2.imread(path, cv2.IMREAD_COLOR)`` typed as what it returns: an ``(H, W, 3)`` uint8 BGR array, or None
    when the file is missing or cannot be decoded.

    OpenCV's stubs type every image as an array of any number type; IMREAD_COLOR always decodes to 8 bits, so the
    ``astype`` here copies nothing and only tells the type checker.
    """
    image = cv2.imread(os.fspath(path), cv2.IMREAD_COLOR)
    return None if image is None else image.astype(np.uint8, copy=False)

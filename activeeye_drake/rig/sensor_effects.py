"""What a real camera adds to the ideal rendered image, as plain functions:
lens distortion (radial, k1 and k2), blur (a Gaussian point-spread function)
and sensor noise (read noise and shot noise, in grey levels). All are off by
default (sensor config); neither method knows of them."""

from __future__ import annotations

import cv2
import numpy as np


def distort_pixels(K: np.ndarray, k1: float, k2: float, uv: np.ndarray) -> np.ndarray:
    """Where ideal (pinhole) pixel positions ``uv`` (N x 2, pixel-centre
    coordinates) appear through a lens with radial distortion: in normalised
    coordinates ``x_d = x (1 + k1 r^2 + k2 r^4)``."""
    uv = np.asarray(uv, float)
    f = np.array([K[0, 0], K[1, 1]])
    c = np.array([K[0, 2], K[1, 2]])
    x = (uv.reshape(-1, 2) - c) / f
    r2 = np.sum(x * x, axis=1, keepdims=True)
    return (x * (1.0 + k1 * r2 + k2 * r2 * r2) * f + c).reshape(uv.shape)


def distortion_maps(K: np.ndarray, k1: float, k2: float, width_px: int,
                    height_px: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``cv2.remap``: for every pixel of the distorted image, where to
    sample the ideal one (the undistorted position, by OpenCV's iterative
    ``undistortPoints``)."""
    u, v = np.meshgrid(np.arange(width_px, dtype=np.float64),
                       np.arange(height_px, dtype=np.float64))
    points = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(points, K, np.array([k1, k2, 0.0, 0.0]), P=K,
                                criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS,
                                          20, 1e-6))
    ideal = ideal.reshape(height_px, width_px, 2).astype(np.float32)
    return ideal[..., 0], ideal[..., 1]


def remap(rgb: np.ndarray, map_u: np.ndarray, map_v: np.ndarray) -> np.ndarray:
    """The image sampled (bilinearly) where the maps say."""
    return cv2.remap(rgb, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def distort_image(rgb: np.ndarray, K: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """The ideal image as a lens with radial distortion shows it."""
    height, width = rgb.shape[:2]
    return remap(rgb, *distortion_maps(K, k1, k2, width, height))


def apply_psf(rgb: np.ndarray, sigma_px: float) -> np.ndarray:
    """Blur by a Gaussian point-spread function of ``sigma_px``."""
    if sigma_px <= 0:
        return rgb
    return cv2.GaussianBlur(rgb, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px,
                            borderType=cv2.BORDER_REPLICATE)


def psf_reach_px(sigma_px: float) -> int:
    """How far, in whole pixels, apply_psf moves light: OpenCV's 8-bit
    Gaussian kernel for a sigma spans 3 sigma either side (its size is
    round(6 sigma + 1), made odd); 0 without blur."""
    if sigma_px <= 0:
        return 0
    size = int(round(6.0 * sigma_px + 1.0)) | 1
    return size // 2


def add_sensor_noise(rgb: np.ndarray, read_grey: float, shot_grey: float,
                     rng: np.random.Generator) -> np.ndarray:
    """Gaussian read noise of standard deviation ``read_grey`` plus shot noise
    whose standard deviation is ``shot_grey`` at full scale (255) and grows
    as the square root of the signal; rounded and clipped to 0..255. In
    single precision (8-bit pixels need no more), in about half the time
    of double precision (measured on a 640 x 480 frame)."""
    if read_grey <= 0 and shot_grey <= 0:
        return rgb
    signal = rgb.astype(np.float32)
    sigma = np.float32(shot_grey ** 2 / 255.0) * signal
    sigma += np.float32(read_grey ** 2)
    np.sqrt(sigma, out=sigma)
    noisy = rng.standard_normal(signal.shape, dtype=np.float32)
    noisy *= sigma
    noisy += signal
    np.rint(noisy, out=noisy)
    np.clip(noisy, 0, 255, out=noisy)
    return noisy.astype(np.uint8)


def distort_face(face, K: np.ndarray, k1: float, k2: float):
    """A ProjectedFace as the distorting lens shows it."""
    import dataclasses as dc

    from activeeye_drake.values import frozen_array
    return dc.replace(face, **{name: frozen_array(distort_pixels(K, k1, k2, getattr(face, name)))
                               for name in ("corner_px", "face_px", "outline_px")})

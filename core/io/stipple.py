"""Dots from a picture: weighted Voronoi stippling (Secord, NPAR 2002) of an image or a word.

Dark areas get many dots, light areas few, and Lloyd iterations spread the dots evenly so no
two pens are asked to touch almost the same spot. Output is in the unit square; `fit` maps
it onto the table.
"""
from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont, ImageOps
from scipy.spatial import cKDTree

MAX_SIDE_PX = 160
"""Images are shrunk to this before stippling: plenty for tens to hundreds of dots."""


def darkness(image: Image.Image) -> np.ndarray:
    """(H, W) ink density in [0, 1] (1 = black), transparent pixels counting as white."""
    img = image.convert("RGBA")
    white = Image.new("RGBA", img.size, (255, 255, 255, 255))
    gray = ImageOps.grayscale(Image.alpha_composite(white, img))
    gray.thumbnail((MAX_SIDE_PX, MAX_SIDE_PX))
    return 1.0 - np.asarray(gray, float) / 255.0


def word_image(text: str, height_px: int = 96) -> Image.Image:
    """A word in black on white, for `stipple`."""
    if not text.strip():
        raise ValueError("type at least one letter")
    font = ImageFont.load_default(size=height_px)
    left, top, right, bottom = ImageDraw.Draw(Image.new("L", (1, 1))).textbbox((0, 0), text, font=font)
    pad = height_px // 8
    img = Image.new("L", (right - left + 2 * pad, bottom - top + 2 * pad), 255)
    ImageDraw.Draw(img).text((pad - left, pad - top), text, fill=0, font=font)
    return img


def stipple(density: np.ndarray, n: int, *, seed: int = 0, iterations: int = 30) -> np.ndarray:
    """(n, 2) dot positions in [0, 1]^2 (x right, y up) following `density` (H, W).

    Raises ValueError when the picture is blank or asks for fewer dots than one.
    """
    if n < 1:
        raise ValueError("ask for at least one dot")
    density = np.asarray(density, float)
    total = density.sum()
    if density.ndim != 2 or total <= 1e-9:
        raise ValueError("the picture is blank: nothing dark to stipple")
    H, W = density.shape
    scale = max(H, W)
    ys, xs = np.mgrid[0:H, 0:W]
    pix = np.stack([(xs.ravel() + 0.5) / scale, (H - ys.ravel() - 0.5) / scale], axis=1)  # y up
    w = density.ravel()
    inked = w > 1e-3
    pix, w = pix[inked], w[inked]
    if len(pix) < n:
        raise ValueError(f"the picture has only {len(pix)} dark pixels: ask for fewer dots than {n}")
    rng = np.random.default_rng(seed)
    pts = pix[rng.choice(len(pix), n, replace=False, p=w / w.sum())]
    for _ in range(iterations):
        owner = cKDTree(pts).query(pix)[1]
        mass = np.bincount(owner, w, minlength=n)
        cx = np.bincount(owner, w * pix[:, 0], minlength=n)
        cy = np.bincount(owner, w * pix[:, 1], minlength=n)
        moved = mass > 0
        pts[moved] = np.stack([cx[moved] / mass[moved], cy[moved] / mass[moved]], axis=1)
    return pts * scale / np.array([W, H])  # back to [0, 1] on each axis


def picture_dots(image: Image.Image, n: int, *, centre: tuple[float, float], width_m: float,
                 seed: int = 0) -> np.ndarray:
    """(n, 2) table positions [m]: `image` stippled into n dots (`darkness`, `stipple`),
    `width_m` wide around `centre`, the picture's aspect kept (`fit`)."""
    dens = darkness(image)
    return fit(stipple(dens, n, seed=seed), centre, width_m, dens.shape[1] / dens.shape[0])


def fit(points01: np.ndarray, centre: tuple[float, float], width_m: float, aspect: float) -> np.ndarray:
    """(n, 2) table positions [m] of unit-square points, `width_m` wide, height = width / aspect."""
    p = np.asarray(points01, float) - 0.5
    return np.asarray(centre, float) + p * np.array([width_m, width_m / aspect])

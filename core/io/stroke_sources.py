"""Strokes from things people draw with: text in a single-stroke (Hershey) font, the paths
of an SVG file, and the outlines or centre lines of a picture, each fitted to a width on
the table.

Both give lists of polylines (P, 2) in metres. A source line that crosses itself is cut
into pieces that do not (`simple_pieces`), since a stroke may not (`tasks.stroke_problem`);
points closer than `MIN_STEP_M` are merged.
"""
from __future__ import annotations

import numpy as np

from core.model.errors import CoreError

CURVE_STEP_M = 0.004
"""Curves of an SVG path are sampled at most this far apart once fitted [m]."""
MIN_STEP_M = 0.0005
"""Consecutive points closer than this are one point [m]."""
MIN_STROKE_M = 0.003
"""Lines shorter than this once fitted are dropped (specks of a picture) [m]."""
SIMPLIFY_M = 0.0005
"""A picture's traced lines are simplified to within this of the pixels' path [m]."""
DEFAULT_FONT = "futural"
"""The Hershey font text is written in (a plain sans-serif of single lines)."""


KINDS = ("text", "svg", "outline", "centre")
"""What `strokes_from` makes strokes of: text, an SVG file, a picture's outlines or centre lines."""


def strokes_from(kind: str, source, *, width_m: float, centre: tuple[float, float], font: str = DEFAULT_FONT
                 ) -> list[np.ndarray]:
    """The one door to the sources: `source` is the text, the SVG file's path, or the
    picture (a PIL image or its file's path) for `kind` of `KINDS`."""
    at = dict(width_m=width_m, centre=centre)
    if kind == "text":
        return text_strokes(source, font=font, **at)
    if kind == "svg":
        return svg_strokes(source, **at)
    if kind not in KINDS:
        raise CoreError(f"strokes are made from {', '.join(KINDS)}, not {kind!r}")
    if isinstance(source, str):
        from PIL import Image, UnidentifiedImageError

        try:
            source = Image.open(source)
        except (OSError, UnidentifiedImageError) as exc:
            raise CoreError(f"{source}: cannot read the picture: {exc}") from exc
    return picture_strokes(source, kind=kind, **at)


def text_strokes(text: str, *, width_m: float, centre: tuple[float, float], font: str = DEFAULT_FONT
                 ) -> list[np.ndarray]:
    """The strokes of `text` in a Hershey font, `width_m` wide, centred at `centre`."""
    from HersheyFonts import HersheyFonts

    if not text.strip():
        raise CoreError("the text to write is empty")
    f = HersheyFonts()
    if font not in f.default_font_names:
        raise CoreError(f"no Hershey font '{font}'; fonts: {', '.join(sorted(f.default_font_names))}")
    f.load_default_font(font)
    f.normalize_rendering(1.0)
    lines = [np.array(s, float) for s in f.strokes_for_text(text) if len(s) >= 2]
    if not lines:
        raise CoreError(f"the text {text!r} has nothing to draw in font '{font}'")
    return _fitted(lines, width_m, centre, flip_y=False)


def svg_strokes(path: str, *, width_m: float, centre: tuple[float, float]) -> list[np.ndarray]:
    """The paths (and lines, polylines, shapes) of the SVG file `path` as strokes,
    `width_m` wide, centred at `centre` (SVG's y axis points down; the table's up)."""
    import svgelements

    try:
        svg = svgelements.SVG.parse(path)
    except (OSError, ValueError, SyntaxError) as exc:
        raise CoreError(f"{path}: cannot read the SVG: {exc}") from exc
    shapes = [e for e in svg.elements() if isinstance(e, svgelements.Shape)]
    boxes = np.array([b for b in (sh.bbox() for sh in shapes) if b is not None], float).reshape(-1, 4)
    if not len(boxes):
        raise CoreError(f"{path}: the SVG has no paths or shapes to draw")
    span = max(float(boxes[:, 2].max() - boxes[:, 0].min()), 1e-12)
    step = span / width_m * CURVE_STEP_M if width_m > 0 else None  # in the SVG's units
    lines = []
    for shape in shapes:
        for sub in svgelements.Path(shape).as_subpaths():
            lines += _sampled_subpath(svgelements.Path(sub), svgelements, step)
    lines = [ln for ln in lines if len(ln) >= 2 and np.ptp(ln, axis=0).max() > 0]
    if not lines:
        raise CoreError(f"{path}: the SVG has no paths or shapes to draw")
    return _fitted(lines, width_m, centre, flip_y=True)


def picture_strokes(image, *, width_m: float, centre: tuple[float, float], kind: str = "outline"
                    ) -> list[np.ndarray]:
    """Strokes of a picture (a PIL image; dark is ink), `width_m` wide, centred at `centre`:
    `kind` 'outline' traces the borders of its dark shapes (scikit-image's contours),
    'centre' their centre lines (its skeleton, cut into lines at the junctions)."""
    from shapely.geometry import LineString

    from core.io.stipple import darkness

    ink = darkness(image)  # (H, W) in [0, 1]
    if kind == "outline":
        from skimage.measure import find_contours

        lines = [c[:, ::-1] for c in find_contours(np.pad(ink, 1), 0.5)]  # (col, row), closed
    elif kind == "centre":
        from skimage.morphology import skeletonize

        lines = [ln[:, ::-1].astype(float) for ln in _skeleton_lines(skeletonize(ink > 0.5))]
    else:
        raise CoreError(f"a picture's strokes are its 'outline' or its 'centre' lines, not {kind!r}")
    lines = [ln for ln in lines if len(ln) >= 2]
    if not lines:
        raise CoreError("the picture has nothing dark to draw")
    fitted = _fitted(lines, width_m, centre, flip_y=True)
    out = []
    for ln in fitted:
        simple = np.asarray(LineString(ln).simplify(SIMPLIFY_M).coords)
        if len(simple) >= 2 and np.linalg.norm(np.diff(simple, axis=0), axis=1).sum() >= MIN_STROKE_M:
            out += simple_pieces(simple)
    if not out:
        raise CoreError("the picture's lines are all shorter than "
                        f"{MIN_STROKE_M * 1000:g} mm at {width_m:g} m wide")
    return out


def _skeleton_lines(skeleton: np.ndarray) -> list[np.ndarray]:
    """The pixel paths (K, 2) (row, col) of a one-pixel-wide skeleton between its ends and
    junctions (pixels with other than two neighbours), and its loops."""
    pix = {(int(r), int(c)) for r, c in np.argwhere(skeleton)}

    def around(p):
        return [(p[0] + dr, p[1] + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)
                if (dr or dc) and (p[0] + dr, p[1] + dc) in pix]

    nodes = {p for p in pix if len(around(p)) != 2}
    used: set[frozenset] = set()
    out = []

    def walk(a, b):
        path = [a, b]
        used.add(frozenset((a, b)))
        while path[-1] not in nodes:
            nxt = [q for q in around(path[-1]) if frozenset((path[-1], q)) not in used]
            if not nxt:
                break
            used.add(frozenset((path[-1], nxt[0])))
            path.append(nxt[0])
            if nxt[0] == path[0]:
                break
        return np.array(path)

    for a in sorted(nodes):
        for b in around(a):
            if frozenset((a, b)) not in used:
                out.append(walk(a, b))
    for a in sorted(pix):  # loops: no end, no junction
        for b in around(a):
            if frozenset((a, b)) not in used:
                out.append(walk(a, b))
    return out


def _sampled_subpath(sub, svgelements, step: float | None = None) -> list[np.ndarray]:
    """A subpath as polylines: straight segments by their ends, curves every `step` (in the
    SVG's units; None: 16 points a curve); a Move starts a new polyline."""
    out: list[list[complex]] = []
    for seg in sub:
        if isinstance(seg, svgelements.Move):
            out.append([complex(seg.end)])
            continue
        if not out:
            out.append([complex(seg.start)])
        if isinstance(seg, (svgelements.Line, svgelements.Close)):
            out[-1].append(complex(seg.end))
            continue
        n = 16 if step is None else max(2, int(np.ceil(seg.length() / max(step, 1e-12))))
        out[-1] += [complex(seg.point(t)) for t in np.linspace(0, 1, n + 1)[1:]]
    return [np.array([[z.real, z.imag] for z in line]) for line in out]


def _fitted(lines: list[np.ndarray], width_m: float, centre, flip_y: bool) -> list[np.ndarray]:
    """The polylines scaled to `width_m` across, centred at `centre`, merged where points
    coincide, and cut where they cross themselves."""
    if width_m <= 0:
        raise CoreError(f"the width must be positive, got {width_m:g} m")
    pts = np.vstack(lines)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    scale = width_m / max(float(hi[0] - lo[0]), 1e-12)
    mid = (lo + hi) / 2
    out = []
    for ln in lines:
        p = (ln - mid) * scale
        if flip_y:
            p[:, 1] = -p[:, 1]
        p = p + np.asarray(centre, float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > MIN_STEP_M])
        p = p[keep]
        if len(p) >= 2:
            out += simple_pieces(p)
    return out


def simple_pieces(points: np.ndarray) -> list[np.ndarray]:
    """The polyline (P, 2) cut into consecutive pieces, each as long as it can be without
    crossing itself (a closed outline stays whole)."""
    from shapely.geometry import LineString

    if len(points) <= 2 or LineString(points).is_simple:  # whole: every prefix of it is simple too
        return [points] if len(points) >= 2 else []
    out, start = [], 0
    k = 2
    while k <= len(points):
        piece = points[start:k]
        if len(piece) > 2 and not LineString(piece).is_simple:
            out.append(points[start:k - 1])
            start = k - 2
        k += 1
    out.append(points[start:])
    return [p for p in out if len(p) >= 2]

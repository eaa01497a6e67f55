"""An optional basemap: raster XYZ tiles (OpenStreetMap by default) draped on the terrain, fetched by the browser.

The server never downloads a tile. It sends one glTF binary whose materials name each tile image by its
absolute URL (``images[].uri``, the user's URL template filled in); the viser client parses it with
three.js's ``GLTFLoader`` (base path ``""``: absolute http(s) URLs are used as they are), and the browser
fetches the images as anonymous CORS requests, so the tile server must send
``Access-Control-Allow-Origin`` (OpenStreetMap's does).

Geometry: the DEM's lon/lat box is cut along the Web-Mercator tile edges of a zoom level chosen so that
at most ``MAX_TILES`` tiles cover it. Each tile becomes one primitive: a regular grid in tile
coordinates (so UVs are exact and neighbouring tiles share their edge vertices), each vertex placed at
its lon/lat on the terrain (local UTM metres, bilinear elevation), with a grey vertex colour that shades
the relief (the tile colour is kept on flat ground). Vertices beyond the DEM are pulled onto its edge, so
the draped map covers exactly the hillshade's rectangle.
"""

from __future__ import annotations

import json
import math
import re
import struct
from dataclasses import dataclass
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import NDArray

from colmas_app.errors import ColmasError
from colmas_app.terrain import Terrain, hillshade
from colmas_app.terrain.visibility import bilinear
from colmas_app.viewer.frame import SceneFrame
from colmas_app.world.world import terrain_bounds_lonlat

__all__ = ["MAX_TILES", "OSM_ATTRIBUTION", "OSM_TEMPLATE", "BasemapGlb", "basemap_glb", "check_attribution",
           "check_template", "choose_zoom", "lonlat_to_tile", "tile_range", "tile_to_lonlat"]

OSM_TEMPLATE = "https://tile.openstreetmap.org/{z}/{x}/{y}.png"
OSM_ATTRIBUTION = "© OpenStreetMap contributors"
MAX_TILES = 100
"""Most tiles requested for one DEM (the zoom is the highest that stays within it)."""
MAX_ZOOM = 19
SAMPLER = {"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}
"""glTF sampler of the tiles: linear, mipmapped, clamped (no seams from wrapping at the tile edges)."""
MAX_TEMPLATE_CHARS = 500
MAX_ATTRIBUTION_CHARS = 200
RELIEF_FLOOR = 0.5
"""Relief shading of the tiles: light = floor + (1 - floor) * hillshade, scaled so flat ground keeps the tile's
colours (and slopes facing away from the sun darken to ~0.59 in linear light)."""
MAX_LAT = 85.05112878
"""Web Mercator's latitude limit."""
_PLACEHOLDER = re.compile(r"\{[^{}]*\}")


def check_template(text: str) -> str:
    """The URL template, stripped; ColmasError naming the fix when it is not a plain http(s) XYZ template."""
    url = text.strip()
    # No URL in the messages: the status Markdown would turn it into a link and show its braces escaped.
    example = "as OpenStreetMap's: https:// then tile.openstreetmap.org/{z}/{x}/{y}.png"
    if not url:
        raise ColmasError(f"tile URL: type a URL template with {{z}}, {{x}} and {{y}} ({example})")
    if len(url) > MAX_TEMPLATE_CHARS:
        raise ColmasError(f"tile URL: {len(url)} characters, at most {MAX_TEMPLATE_CHARS} allowed")
    if any(c.isspace() or c in "\"'<>\\`" or ord(c) < 32 for c in url):
        raise ColmasError("tile URL: no spaces, quotes, backslashes or angle brackets allowed "
                          f"(percent-encode them; {example})")
    parts = urlsplit(url)
    if parts.scheme.lower() not in ("http", "https") or not parts.netloc:
        raise ColmasError(f"tile URL: must start with http:// or https:// and name a host ({example})")
    found = _PLACEHOLDER.findall(url)
    missing = [p for p in ("{z}", "{x}", "{y}") if p not in found]
    if missing:
        raise ColmasError(f"tile URL: {', '.join(missing)} missing; the browser fills in the zoom {{z}} and "
                          f"the tile column {{x}} and row {{y}} ({example})")
    unknown = sorted({p for p in found if p not in ("{z}", "{x}", "{y}")})
    if unknown:
        raise ColmasError(f"tile URL: unknown placeholder {', '.join(unknown)}; only {{z}}, {{x}} and {{y}} "
                          "are filled in (name one subdomain instead of {s})")
    if "{" in _PLACEHOLDER.sub("", url) or "}" in _PLACEHOLDER.sub("", url):
        raise ColmasError("tile URL: unbalanced braces { }")
    return url


def check_attribution(text: str) -> str:
    """The attribution text, stripped; ColmasError when it is empty, too long or holds markup."""
    out = " ".join(text.split())
    if not out:
        raise ColmasError(f"attribution: name the tiles' source (the tile provider requires it, e.g. {OSM_ATTRIBUTION!r})")
    if len(out) > MAX_ATTRIBUTION_CHARS:
        raise ColmasError(f"attribution: {len(out)} characters, at most {MAX_ATTRIBUTION_CHARS} allowed")
    if any(c in "<>[]`*_\\|#" for c in out):
        raise ColmasError("attribution: plain text only (no < > [ ] ` * _ \\ | #)")
    return out


def lonlat_to_tile(lon: NDArray[np.float64] | float, lat: NDArray[np.float64] | float,
                   zoom: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fractional Web-Mercator tile column and row (x east, y south) of WGS84 degrees at ``zoom``."""
    n = 2.0 ** zoom
    lat_r = np.radians(np.clip(np.asarray(lat, dtype=np.float64), -MAX_LAT, MAX_LAT))
    x = (np.asarray(lon, dtype=np.float64) + 180.0) / 360.0 * n
    y = (1.0 - np.arcsinh(np.tan(lat_r)) / math.pi) / 2.0 * n
    return x, y


def tile_to_lonlat(x: NDArray[np.float64] | float, y: NDArray[np.float64] | float,
                   zoom: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """WGS84 degrees of fractional tile coordinates (the inverse of :func:`lonlat_to_tile`)."""
    n = 2.0 ** zoom
    lon = np.asarray(x, dtype=np.float64) / n * 360.0 - 180.0
    lat = np.degrees(np.arctan(np.sinh(math.pi * (1.0 - 2.0 * np.asarray(y, dtype=np.float64) / n))))
    return lon, lat


def tile_range(bounds: tuple[float, float, float, float], zoom: int) -> tuple[int, int, int, int]:
    """(x0, x1, y0, y1), inclusive, of the tiles covering the lon/lat box (lon0, lat0, lon1, lat1)."""
    lon0, lat0, lon1, lat1 = bounds
    fx, fy = lonlat_to_tile(np.array([lon0, lon1]), np.array([lat1, lat0]), zoom)  # north edge: smallest row
    last = 2 ** zoom - 1
    x0, x1 = (min(max(int(math.floor(v)), 0), last) for v in fx)
    y0, y1 = (min(max(int(math.floor(v)), 0), last) for v in fy)
    return x0, x1, y0, y1


def choose_zoom(bounds: tuple[float, float, float, float], max_tiles: int = MAX_TILES) -> int:
    """The highest zoom (<= 19) whose tiles covering ``bounds`` number at most ``max_tiles`` (at least zoom 0)."""
    best = 0
    for z in range(MAX_ZOOM + 1):
        x0, x1, y0, y1 = tile_range(bounds, z)
        if (x1 - x0 + 1) * (y1 - y0 + 1) > max_tiles:
            break
        best = z
    return best


@dataclass(frozen=True)
class BasemapGlb:
    """The draped basemap as sent to the browser."""

    glb: bytes
    zoom: int
    tiles: tuple[tuple[int, int], ...]
    """(x, y) of every tile the browser will request."""
    urls: tuple[str, ...]


def basemap_glb(terrain: Terrain, frame: SceneFrame, template: str, *, vertex_budget: int = 161 ** 2,
                max_tiles: int = MAX_TILES) -> BasemapGlb:
    """The terrain as one textured primitive per tile; z unexaggerated above the lowest cell (as the hillshade mesh)."""
    template = check_template(template)
    bounds = terrain_bounds_lonlat(terrain)
    zoom = choose_zoom(bounds, max_tiles)
    x0, x1, y0, y1 = tile_range(bounds, zoom)
    fx, fy = lonlat_to_tile(np.array([bounds[0], bounds[2]]), np.array([bounds[3], bounds[1]]), zoom)
    tiles = [(tx, ty) for ty in range(y0, y1 + 1) for tx in range(x0, x1 + 1)]
    k = max(2, int(math.sqrt(vertex_budget / len(tiles))))  # vertices per side of each tile's grid
    blob = bytearray()
    views: list[dict[str, int]] = []
    accessors: list[dict[str, object]] = []
    primitives = []

    def add(data: NDArray[np.generic], kind: str, component: int, target: int, **extra: object) -> int:
        raw = data.tobytes()
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw), "target": target})
        blob.extend(raw + b"\0" * (-len(raw) % 4))
        accessors.append({"bufferView": len(views) - 1, "componentType": component, "count": int(data.shape[0]),
                          "type": kind, **extra})
        return len(accessors) - 1

    shade = hillshade(terrain)
    flat = RELIEF_FLOOR + (1.0 - RELIEF_FLOOR) * math.sin(math.radians(45.0))  # hillshade's sun is 45 degrees up
    gi, gj = np.meshgrid(np.arange(k - 1), np.arange(k - 1), indexing="ij")
    q = (gi * k + gj).ravel()
    faces = np.concatenate([np.column_stack([q, q + k + 1, q + 1]),  # counter-clockwise seen from above
                            np.column_stack([q, q + k, q + k + 1])]).astype(np.uint32).ravel()
    for m, (tx, ty) in enumerate(tiles):
        us = np.linspace(max(float(tx), float(fx[0])), min(tx + 1.0, float(fx[1])), k)
        vs = np.linspace(max(float(ty), float(fy[0])), min(ty + 1.0, float(fy[1])), k)
        gv, gu = np.meshgrid(vs, us, indexing="ij")  # rows go south (tile y), columns east
        lon, lat = tile_to_lonlat(gu.ravel(), gv.ravel(), zoom)
        x, y = terrain.to_xy(lon, lat)
        x = np.clip(np.asarray(x), 0.0, terrain.width_m - 1e-6)
        y = np.clip(np.asarray(y), 0.0, terrain.height_m - 1e-6)
        z = np.asarray(terrain.elevation_at(x, y), dtype=np.float64)
        z = np.where(np.isfinite(z), z, frame.base_m)
        pos = np.column_stack([x - frame.centre_x_m, y - frame.centre_y_m, z - frame.base_m]).astype(np.float32)
        uv = np.column_stack([gu.ravel() - tx, gv.ravel() - ty]).astype(np.float32)
        light = np.minimum((RELIEF_FLOOR + (1.0 - RELIEF_FLOOR) * bilinear(shade, terrain.cell_m, x, y)) / flat, 1.0)
        rgb = np.repeat(np.nan_to_num(light, nan=1.0)[:, None], 3, axis=1).astype(np.float32)
        a_pos = add(pos, "VEC3", 5126, 34962, min=pos.min(axis=0).tolist(), max=pos.max(axis=0).tolist())
        a_uv = add(uv, "VEC2", 5126, 34962)
        a_rgb = add(rgb, "VEC3", 5126, 34962)  # glTF multiplies the texture by COLOR_0 (linear)
        a_idx = add(faces, "SCALAR", 5125, 34963)
        primitives.append({"attributes": {"POSITION": a_pos, "TEXCOORD_0": a_uv, "COLOR_0": a_rgb}, "indices": a_idx,
                           "material": m})
    urls = tuple(template.replace("{z}", str(zoom)).replace("{x}", str(tx)).replace("{y}", str(ty)) for tx, ty in tiles)
    doc = {
        "asset": {"version": "2.0", "generator": "colmas basemap"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "basemap"}],
        "meshes": [{"primitives": primitives}],
        "materials": [{"name": f"tile {zoom}/{tx}/{ty}", "doubleSided": True,
                       "pbrMetallicRoughness": {"baseColorTexture": {"index": m}, "metallicFactor": 0.0,
                                                "roughnessFactor": 1.0},
                       "extensions": {"KHR_materials_unlit": {}}} for m, (tx, ty) in enumerate(tiles)],
        "samplers": [SAMPLER],
        "textures": [{"sampler": 0, "source": m} for m in range(len(tiles))],
        "images": [{"uri": u} for u in urls],
        "buffers": [{"byteLength": len(blob)}], "bufferViews": views, "accessors": accessors,
    }
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    glb = (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(text), 0x4E4F534A) + text
           + struct.pack("<II", len(blob), 0x004E4942) + bytes(blob))
    return BasemapGlb(glb=glb, zoom=zoom, tiles=tuple(tiles), urls=urls)

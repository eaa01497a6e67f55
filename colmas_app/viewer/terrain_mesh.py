"""The terrain as a coloured triangle mesh for display, downsampled so a browser gets a few MB at most.

Large rasters are thinned to at most ``MAX_DISPLAY_VERTICES`` per side for display only; the
simulation and click picking keep the full grid. Colours are the terrain's hypsometric tint blended
with its hillshade (:mod:`colmas_app.terrain.shading`), computed on the thinned grid so a 4000² DEM
costs no more than a small one. Vertex z is unexaggerated (metres above the lowest cell): the scene
scales the mesh node by the vertical exaggeration.

The mesh is sent as an *unlit* GLB (``KHR_materials_unlit``): the hillshade is already in the colours,
and a lit PBR surface covering the whole view made each frame cost ~300 ms under software WebGL
(measured: 3 frames/s while a run streams, against 30+ unlit).
"""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import trimesh
from numpy.typing import NDArray
from trimesh.visual import ColorVisuals

from colmas_app.terrain import Terrain, elevation_colours
from colmas_app.viewer.frame import SceneFrame

__all__ = ["DEFAULT_DETAIL", "DETAIL_LEVELS", "MAX_DISPLAY_VERTICES", "display_indices", "display_terrain", "srgb_to_linear_bytes", "terrain_glb", "terrain_trimesh",
           "unlit_glb"]

MAX_DISPLAY_VERTICES = 257
"""Most vertices per side of the displayed terrain mesh."""
DETAIL_LEVELS = {"low": 97, "medium": 161, "high": MAX_DISPLAY_VERTICES}
"""Terrain display detail (Map panel): most vertices per side. Software WebGL is bound by the terrain's
vertices while a run streams: on the default scenario, 257 per side drew 22–26 frames/s, 161 drew 33, 129 drew 33–39."""
DEFAULT_DETAIL = "medium"


def display_indices(n: int, max_vertices: int = MAX_DISPLAY_VERTICES) -> NDArray[np.intp]:
    """Evenly strided indices into ``n`` cells, at most ``max_vertices`` of them, first and last included."""
    if n <= max_vertices:
        return np.arange(n, dtype=np.intp)
    stride = math.ceil((n - 1) / (max_vertices - 1))
    idx = np.arange(0, n, stride, dtype=np.intp)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1) if idx.size < max_vertices else np.append(idx[:-1], n - 1)
    return idx


def display_terrain(terrain: Terrain, max_vertices: int = MAX_DISPLAY_VERTICES) -> tuple[Terrain, NDArray[np.intp], NDArray[np.intp]]:
    """A thinned copy of the terrain (same frame) and the row/column indices it kept."""
    rows = display_indices(terrain.shape[0], max_vertices)
    cols = display_indices(terrain.shape[1], max_vertices)
    if rows.size == terrain.shape[0] and cols.size == terrain.shape[1]:
        return terrain, rows, cols
    cell = terrain.cell_m * max(terrain.shape[0] / rows.size, terrain.shape[1] / cols.size)
    thin = Terrain(terrain.elevation_m[np.ix_(rows, cols)], cell_m=cell, crs=terrain.crs,
                   origin_e=terrain.origin_e, origin_n=terrain.origin_n,
                   valid=terrain.valid[np.ix_(rows, cols)], source=terrain.source)
    return thin, rows, cols


def terrain_trimesh(terrain: Terrain, frame: SceneFrame, max_vertices: int = MAX_DISPLAY_VERTICES) -> trimesh.Trimesh:
    """The terrain surface in scene x/y (z unexaggerated, above the lowest cell) with per-vertex colours."""
    thin, rows, cols = display_terrain(terrain, max_vertices)
    xs = terrain.x_centres_m[cols] - frame.centre_x_m
    ys = terrain.y_centres_m[rows] - frame.centre_y_m
    gx, gy = np.meshgrid(xs, ys)
    z = thin.elevation_m - frame.base_m
    vertices = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()]).astype(np.float32)
    ny, nx = z.shape
    k = (np.arange(ny - 1)[:, None] * nx + np.arange(nx - 1)[None, :]).ravel()
    # Counter-clockwise seen from above (+z), so the faces point up.
    faces = np.concatenate([
        np.column_stack([k, k + 1, k + nx + 1]),
        np.column_stack([k, k + nx + 1, k + nx]),
    ]).astype(np.int64)
    rgb = srgb_to_linear_bytes(elevation_colours(thin).reshape(-1, 3))
    rgba = np.column_stack([rgb, np.full(rgb.shape[0], 255, dtype=np.uint8)])
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    mesh.visual = ColorVisuals(mesh=mesh, vertex_colors=rgba)
    return mesh


def srgb_to_linear_bytes(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """sRGB colour bytes as linear-light bytes: glTF vertex colours are linear, and the browser re-encodes them."""
    c = rgb.astype(np.float64) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.round(255.0 * linear).astype(np.uint8)


def unlit_glb(glb: bytes) -> bytes:
    """The GLB with one unlit, vertex-coloured material on every primitive (KHR_materials_unlit)."""
    magic, version, _ = struct.unpack_from("<III", glb, 0)
    json_len, json_type = struct.unpack_from("<II", glb, 12)
    assert magic == 0x46546C67 and json_type == 0x4E4F534A, "not a GLB with a JSON chunk first"
    doc = json.loads(glb[20:20 + json_len])
    doc["materials"] = [{"name": "terrain", "doubleSided": True,
                         "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                  "roughnessFactor": 1.0},
                         "extensions": {"KHR_materials_unlit": {}}}]
    doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_materials_unlit"})
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            prim["material"] = 0
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    rest = glb[20 + json_len:]
    header = struct.pack("<III", magic, version, 12 + 8 + len(text) + len(rest))
    return header + struct.pack("<II", len(text), json_type) + text + rest


def terrain_glb(terrain: Terrain, frame: SceneFrame, max_vertices: int = MAX_DISPLAY_VERTICES) -> bytes:
    """:func:`terrain_trimesh` as an unlit GLB, ready for ``scene.add_glb``."""
    glb = terrain_trimesh(terrain, frame, max_vertices).export(file_type="glb")
    assert isinstance(glb, bytes)
    return unlit_glb(glb)

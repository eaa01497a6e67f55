"""Picking what is drawn under the cursor: a click's ray against the shapes the scene shows.

A click arrives as a ray in scene coordinates. :func:`pick_ray` intersects it with the drawn shapes
(target spheres, UAV glyphs at their flight altitude, constraint arrows and rings, zone cylinders
and extruded polygons up to their tops) and with the terrain, and returns the feature whose shape
the ray meets first. Opaque markers (targets, UAVs, constraints) are tried before the translucent
zone volumes they may sit inside; among markers, and then among zones, the one nearest to the
camera wins. Anything behind the terrain along the ray is hidden, so it is not picked. Marker
shapes are widened by a few screen pixels (``slack_rad``: radians per pixel times pixels) so a
click on a small glyph's edge still hits it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import Point, Polygon

__all__ = ["Shapes", "pick_ray", "ray_capsule", "ray_cylinder", "ray_prism", "ray_sphere"]

Vec = NDArray[np.float64]


@dataclass
class Shapes:
    """The pickable shapes in scene coordinates, each tagged with its feature id."""

    spheres: list[tuple[str, Vec, float]]
    """Targets and UAV glyphs: (id, centre, radius)."""
    rings: list[tuple[str, Vec, float, float]]
    """No-flight-target rings, flat and facing up: (id, centre, inner radius, outer radius)."""
    capsules: list[tuple[str, Vec, Vec, float]]
    """Constraint arrows: (id, start, end, radius)."""
    cylinders: list[tuple[str, Vec, float, float, float]]
    """Circular zones: (id, axis (x, y), radius, bottom z, top z)."""
    prisms: list[tuple[str, Vec, float, float]]
    """Polygon zones: (id, (K, 2) ring, bottom z, top z)."""


def ray_sphere(o: Vec, d: Vec, centre: Vec, radius: float) -> float | None:
    """Ray parameter of the first hit of a sphere (d unit length), None if missed."""
    oc = o - centre
    b = float(oc @ d)
    c = float(oc @ oc) - radius * radius
    disc = b * b - c
    if disc < 0:
        return None
    t = -b - math.sqrt(disc)
    if t < 0:
        t = -b + math.sqrt(disc)
    return t if t >= 0 else None


def ray_capsule(o: Vec, d: Vec, a: Vec, b: Vec, radius: float) -> float | None:
    """Ray parameter where the ray passes within ``radius`` of the segment a-b (its closest approach)."""
    u = b - a
    w = o - a
    uu, ud, uw, dw = float(u @ u), float(u @ d), float(u @ w), float(d @ w)
    den = uu - ud * ud
    s = float(np.clip((uw - ud * dw) / den, 0.0, 1.0)) if den > 1e-12 else 0.0
    t = max(0.0, float((a + s * u - o) @ d))
    # Closest point of the segment to the ray point at t, refined once.
    p = o + t * d
    s = float(np.clip((p - a) @ u / uu, 0.0, 1.0)) if uu > 1e-12 else 0.0
    q = a + s * u
    t = max(0.0, float((q - o) @ d))
    return t if float(np.linalg.norm(o + t * d - q)) <= radius else None


def ray_cylinder(o: Vec, d: Vec, axis_xy: Vec, radius: float, z0: float, z1: float) -> float | None:
    """Ray parameter of the first hit of a vertical solid cylinder (side or caps)."""
    hits: list[float] = []
    ox, oy = o[0] - axis_xy[0], o[1] - axis_xy[1]
    a = d[0] * d[0] + d[1] * d[1]
    if a > 1e-12:
        b = ox * d[0] + oy * d[1]
        c = ox * ox + oy * oy - radius * radius
        disc = b * b - a * c
        if disc >= 0:
            for t in ((-b - math.sqrt(disc)) / a, (-b + math.sqrt(disc)) / a):
                if t >= 0 and z0 <= o[2] + t * d[2] <= z1:
                    hits.append(t)
    for z in (z0, z1):
        if abs(d[2]) > 1e-12:
            t = (z - o[2]) / d[2]
            if t >= 0 and math.hypot(ox + t * d[0], oy + t * d[1]) <= radius:
                hits.append(t)
    if math.hypot(ox, oy) <= radius and z0 <= o[2] <= z1:
        hits.append(0.0)
    return min(hits) if hits else None


def ray_prism(o: Vec, d: Vec, ring: Vec, z0: float, z1: float) -> float | None:
    """Ray parameter of the first hit of a vertical prism over a polygon (walls or caps)."""
    poly = Polygon(ring)
    hits: list[float] = []
    for z in (z0, z1):
        if abs(d[2]) > 1e-12:
            t = (z - o[2]) / d[2]
            if t >= 0 and poly.covers(Point(o[0] + t * d[0], o[1] + t * d[1])):
                hits.append(t)
    k = len(ring)
    for i in range(k):
        p, q = ring[i], ring[(i + 1) % k]
        e = q - p
        den = d[0] * e[1] - d[1] * e[0]
        if abs(den) < 1e-12:
            continue
        # o + t d = p + s e in x, y
        w = p - o[:2]
        t = (w[0] * e[1] - w[1] * e[0]) / den
        s = (w[0] * d[1] - w[1] * d[0]) / den
        if t >= 0 and 0.0 <= s <= 1.0 and z0 <= o[2] + t * d[2] <= z1:
            hits.append(t)
    return min(hits) if hits else None


def pick_ray(shapes: Shapes, ray_origin: ArrayLike, ray_direction: ArrayLike, *,
             terrain_t: float | None = None, slack_rad: float = 0.0) -> str | None:
    """The id of the feature drawn first along the ray (markers before zones), or None.

    ``terrain_t`` is the ray parameter (in units of the normalised direction) where the ray meets
    the terrain: shapes behind it are hidden. ``slack_rad`` widens markers by that angle.
    """
    o = np.asarray(ray_origin, dtype=np.float64).reshape(3)
    d = np.asarray(ray_direction, dtype=np.float64).reshape(3)
    d = d / np.linalg.norm(d)
    limit = math.inf if terrain_t is None else terrain_t

    def slack(p: Vec) -> float:
        return slack_rad * float(np.linalg.norm(p - o))

    markers: list[tuple[float, str]] = []
    for fid, c, r in shapes.spheres:
        t = ray_sphere(o, d, c, r + slack(c))
        if t is not None and t <= limit:
            markers.append((t, fid))
    for fid, c, r_in, r_out in shapes.rings:
        if abs(d[2]) > 1e-12:
            t = float((c[2] - o[2]) / d[2])
            grow = slack(c)
            if 0 <= t <= limit and r_in - grow <= math.hypot(*(o[:2] + t * d[:2] - c[:2])) <= r_out + grow:
                markers.append((t, fid))
    for fid, a, b, r in shapes.capsules:
        t = ray_capsule(o, d, a, b, r + slack((a + b) / 2))
        if t is not None and t <= limit:
            markers.append((t, fid))
    if markers:
        return min(markers)[1]
    zones: list[tuple[float, str]] = []
    for fid, axis, r, z0, z1 in shapes.cylinders:
        t = ray_cylinder(o, d, axis, r, z0, z1)
        if t is not None and t <= limit:
            zones.append((t, fid))
    for fid, ring, z0, z1 in shapes.prisms:
        t = ray_prism(o, d, ring, z0, z1)
        if t is not None and t <= limit:
            zones.append((t, fid))
    return min(zones)[1] if zones else None

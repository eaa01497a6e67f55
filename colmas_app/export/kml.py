"""KML for Google Earth: one coloured, closed line per UAV pattern at its altitude, targets and UAV starts as placemarks.

Lines use ``altitudeMode`` absolute (metres above mean sea level) with the UAV's flight altitude and
follow the path flown around obstacles (the same waypoints as the ``.plan`` export,
:func:`colmas_app.export.plan.mission_waypoints`). KML colours are ``aabbggrr``. The text is built
with :mod:`xml.etree.ElementTree`, so names are escaped.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from colmas_app.engine.engine import Engine
from colmas_app.export.plan import mission_waypoints
from colmas_app.terrain import Terrain

__all__ = ["KML_NS", "kml_colour", "solution_kml", "write_kml"]

KML_NS = "http://www.opengis.net/kml/2.2"


def kml_colour(hex_rgb: str, alpha: int = 255) -> str:
    """``#rrggbb`` as KML's ``aabbggrr``."""
    h = hex_rgb.lstrip("#")
    if len(h) != 6:
        h = "808080"
    return f"{alpha:02x}{h[4:6]}{h[2:4]}{h[0:2]}".lower()


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    e = ET.SubElement(parent, tag)
    if text is not None:
        e.text = text
    return e


def _point(folder: ET.Element, name: str, description: str, coords: str, style: str | None = None) -> None:
    pm = _sub(folder, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "description", description)
    if style:
        _sub(pm, "styleUrl", f"#{style}")
    pt = _sub(pm, "Point")
    _sub(pt, "altitudeMode", "absolute")
    _sub(pt, "coordinates", coords)


def solution_kml(engine: Engine, terrain: Terrain, *, name: str = "COLMAS patrol") -> bytes:
    """The current patterns, targets and UAV starts as a KML document (UTF-8 bytes)."""
    ET.register_namespace("", KML_NS)
    root = ET.Element("kml", xmlns=KML_NS)
    doc = _sub(root, "Document")
    _sub(doc, "name", name)
    space = engine.space
    for uav, spec in space.uavs.items():
        style = _sub(doc, "Style", None)
        style.set("id", f"uav-{uav}")
        line = _sub(style, "LineStyle")
        _sub(line, "color", kml_colour(spec.colour))
        _sub(line, "width", "4")
        icon = _sub(style, "IconStyle")
        _sub(icon, "color", kml_colour(spec.colour))
    patterns = _sub(doc, "Folder")
    _sub(patterns, "name", "Patterns")
    for uav in space.uavs:
        found = mission_waypoints(engine, terrain, uav)
        if found is None:
            continue
        points, first = found
        cycle = [*points[first:], points[first]]
        pm = _sub(patterns, "Placemark")
        _sub(pm, "name", f"{uav} pattern")
        _sub(pm, "description", "targets " + " → ".join(w.target for w in cycle[:-1] if w.target))
        _sub(pm, "styleUrl", f"#uav-{uav}")
        ls = _sub(pm, "LineString")
        _sub(ls, "tessellate", "0")
        _sub(ls, "altitudeMode", "absolute")
        _sub(ls, "coordinates", " ".join(f"{w.lon:.7f},{w.lat:.7f},{w.altitude_m:.1f}" for w in cycle))
    targets = _sub(doc, "Folder")
    _sub(targets, "name", "Targets")
    for tid in space.target_ids:
        xy = space.target_position(tid)
        lon, lat = terrain.to_lonlat(float(xy[0]), float(xy[1]))
        z = float(terrain.elevation_at(float(xy[0]), float(xy[1])))
        _point(targets, tid, "target", f"{lon:.7f},{lat:.7f},{z:.1f}")
    starts = _sub(doc, "Folder")
    _sub(starts, "name", "UAV starts")
    for uav, spec in space.uavs.items():
        lon, lat = terrain.to_lonlat(*spec.start_xy)
        z = float(terrain.elevation_at(*spec.start_xy))
        _point(starts, f"{uav} start", f"{uav}: {spec.speed_mps:g} m/s at {spec.altitude_m:.0f} m AMSL",
               f"{lon:.7f},{lat:.7f},{z:.1f}", style=f"uav-{uav}")
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def write_kml(path: str | Path, content: bytes) -> None:
    """Write the KML next to ``path`` and rename it into place (never half-written)."""
    import os
    import tempfile

    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(content)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

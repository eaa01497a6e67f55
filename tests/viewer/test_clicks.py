"""One click handled once and in order: the pairing of viser's node and scene reports, and the editor's queue.

The socket tests send what Debian's Chromium was seen sending for one click on the danger zone
(``colmas_app/viewer/clicks.py``): a ``SceneNodeClickMessage`` and a ``ScenePointerMessage`` with the
same screen position and camera origin but ray directions a pixel apart, in either order. They go
through viser's real dispatch over a bare WebSocket, so they are deterministic where a browser is not.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from colmas_app.viewer.app import ViewerApp
from colmas_app.viewer.clicks import MAX_WAITING, PAIR_WINDOW_S, ClickPairs, SerialQueue, screen_tolerance
from tests.viewer.conftest import wait_for
from tests.viewer.raw_client import open_socket, register, send

TOL = (0.005, 0.005)
EYE = (0.0, 0.0, 1000.0)


class Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_the_other_report_of_one_click_is_skipped_in_either_order() -> None:
    pairs = ClickPairs(clock=Clock())
    assert not pairs.is_second_report("node", 1, (0.5, 0.5), EYE, TOL)
    assert pairs.is_second_report("scene", 1, (0.5, 0.5), EYE, TOL)
    assert not pairs.is_second_report("scene", 1, (0.2, 0.3), EYE, TOL)
    assert pairs.is_second_report("node", 1, (0.202, 0.301), EYE, TOL)  # pointerdown vs pointerup pixel


def test_a_second_click_on_the_same_spot_is_a_new_click_however_soon() -> None:
    pairs = ClickPairs(clock=Clock())
    for _ in range(3):  # scene reports only (bare terrain): every one a click
        assert not pairs.is_second_report("scene", 1, (0.5, 0.5), EYE, TOL)
    pairs = ClickPairs(clock=Clock())
    # twice on a zone: node, scene, node, scene -- two clicks, each handled once
    seen = [pairs.is_second_report(k, 1, (0.5, 0.5), EYE, TOL) for k in ("node", "scene", "node", "scene")]
    assert seen == [False, True, False, True]
    # twice on a zone, the first scene report late (the page's throttle timer starved): still two
    pairs = ClickPairs(clock=Clock())
    seen = [pairs.is_second_report(k, 1, (0.5, 0.5), EYE, TOL) for k in ("node", "node", "scene", "scene")]
    assert seen == [False, False, True, True]


def test_reports_pair_only_within_one_client_camera_pixel_and_window() -> None:
    clock = Clock()
    pairs = ClickPairs(clock=clock)
    assert not pairs.is_second_report("node", 1, (0.5, 0.5), EYE, TOL)
    assert not pairs.is_second_report("scene", 2, (0.5, 0.5), EYE, TOL)  # another tab's click
    assert not pairs.is_second_report("scene", 1, (0.5, 0.5), (0.0, 5.0, 1000.0), TOL)  # the camera moved
    assert not pairs.is_second_report("scene", 1, (0.51, 0.5), EYE, TOL)  # 12 px away
    clock.now_s += PAIR_WINDOW_S + 0.1
    assert not pairs.is_second_report("scene", 1, (0.5, 0.5), EYE, TOL)  # the node report is too old
    assert screen_tolerance(type("C", (), {"camera": type("K", (), {"image_width": 700, "image_height": 350})})) \
        == (3.5 / 700, 3.5 / 350)


def test_the_queue_runs_callbacks_one_at_a_time_in_arrival_order() -> None:
    queue = SerialQueue("test-queue")
    done: list[int] = []
    running = [0, 0]  # now, most at once
    lock = threading.Lock()

    def work(i: int) -> None:
        with lock:
            running[0] += 1
            running[1] = max(running)
        time.sleep(0.002 * (i % 3))
        done.append(i)
        with lock:
            running[0] -= 1

    callback = queue.wrap(work)
    for i in range(40):  # as viser's event loop awaits them, one message after the other
        coro = callback(i)
        with pytest.raises(StopIteration):
            coro.send(None)  # it finishes without suspending: nothing else runs on the loop meanwhile
    queue.drain()
    queue.close()
    assert done == list(range(40)) and running[1] == 1


def test_a_tab_flooding_the_queue_holds_another_tab_up_by_one_callback_and_is_bounded() -> None:
    queue = SerialQueue("test-fair")
    started, gate = threading.Event(), threading.Event()
    ran: list[tuple[int, int]] = []

    def work(event: Any) -> None:
        started.set()
        gate.wait(10.0)
        ran.append((event.client_id, event.n))

    def event(tab: int, n: int) -> Any:
        return type("E", (), {"client_id": tab, "n": n})()

    queue.put(work, event(1, 0))
    assert started.wait(10.0)  # tab 1's first callback runs (held at the gate) ...
    for n in range(1, MAX_WAITING + 50):  # ... and it floods
        queue.put(work, event(1, n))
    queue.put(work, event(2, 0))
    queue.put(work, event(2, 1))
    gate.set()
    queue.drain()
    queue.close()
    assert queue.dropped == 49  # one ran at once, MAX_WAITING waited, the rest were refused
    assert ran[:5] == [(1, 0), (1, 1), (2, 0), (1, 2), (2, 1)]  # the tabs take turns
    assert [n for tab, n in ran if tab == 1] == list(range(MAX_WAITING + 1))  # each tab's in its order


# ---------------------------------------------------------------------------------------- over a socket
@pytest.fixture
def sockets(app: ViewerApp) -> Iterator[list[tuple[Any, int]]]:
    """Two bare clients of the editor (a viser client id each)."""
    opened = []
    for _ in range(2):
        ws = open_socket(app)
        opened.append((ws, register(ws, app)))
    yield opened
    for ws, _ in opened:
        ws.close()


def _ray(app: ViewerApp, dx: float, dy: float, *, skew: float = 0.0) -> list[float]:
    """A unit ray from EYE to the ground dx, dy metres from the map centre (``skew``: turned a little)."""
    f = app.scene.frame
    d = f.ground(f.centre_x_m + dx, f.centre_y_m + dy) - np.asarray(EYE)
    d = d / np.linalg.norm(d) + np.array([skew, -skew, 0.0])
    return [float(v) for v in d / np.linalg.norm(d)]


def _scene_click(ws: Any, ray: list[float], screen: tuple[float, float], eye: Any = EYE) -> None:
    send(ws, "ScenePointerMessage", event_type="click", ray_origin=tuple(eye), ray_direction=ray,
         screen_pos=[list(screen)], modifier=None)


def _node_click(ws: Any, name: str, ray: list[float], screen: tuple[float, float], eye: Any = EYE) -> None:
    send(ws, "SceneNodeClickMessage", name=name, instance_index=None, ray_origin=tuple(eye), ray_direction=ray,
         screen_pos=list(screen), modifier=None, owner="")


_BARRIERS = itertools.count(1)


def _settle(app: ViewerApp, ws: Any, client_id: int) -> None:
    """Wait until the editor has handled every message ``ws`` sent so far.

    viser dispatches one socket's messages in order and the editor's callbacks only queue their work,
    so once a camera report sent last has arrived, everything before it is on the queue: drain it.
    """
    z = 1000.0 + next(_BARRIERS)  # a height no earlier report had
    send(ws, "ViewerCameraMessage", wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, z), fov=1.0, near=0.1,
         far=1e5, image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    client = app.server.get_clients()[client_id]
    wait_for(lambda: float(client.camera.position[2]) == pytest.approx(z, abs=1e-9), what="the last message")
    app.editor.queue.drain()


def test_a_click_on_a_zone_in_measure_mode_adds_one_point_whichever_report_comes_first(app, sockets) -> None:
    app.editor.mode.value = "measure"
    ws, cid = sockets[0]
    # the browser's order (node first), then the scene report first; rays a pixel apart as measured
    _node_click(ws, "/layers/zones/dz-1", _ray(app, 0.0, -2000.0, skew=0.0009), (0.5, 0.5))
    _scene_click(ws, _ray(app, 0.0, -2000.0), (0.5, 0.5))
    _scene_click(ws, _ray(app, 100.0, -2000.0), (0.55, 0.5))
    _node_click(ws, "/layers/zones/dz-1", _ray(app, 100.0, -2000.0, skew=0.0009), (0.55, 0.5))
    _settle(app, ws, cid)
    points = app.editor.measure.points
    assert len(points) == 2, points  # two clicks on the zone: two points, not four
    assert points[1][0] - points[0][0] == pytest.approx(100.0, abs=30.0)


def test_two_clicks_on_the_same_spot_both_add_a_point(app, sockets) -> None:
    app.editor.mode.value = "measure"
    ws, cid = sockets[0]
    ray = _ray(app, -1000.0, 1200.0)
    _scene_click(ws, ray, (0.4, 0.4))
    _scene_click(ws, ray, (0.4, 0.4))  # the same pixel at once: the user clicked twice
    _settle(app, ws, cid)
    points = app.editor.measure.points
    assert len(points) == 2 and points[0] == points[1], points


def test_clicks_are_handled_in_the_order_they_were_sent(app, sockets) -> None:
    app.editor.mode.value = "measure"
    ws, cid = sockets[0]
    xs = [-1500.0 + 150.0 * i for i in range(12)]
    for i, dx in enumerate(xs):
        _scene_click(ws, _ray(app, dx, 1000.0), (0.1 + 0.05 * i, 0.3))
    _settle(app, ws, cid)
    got = [p[0] - app.scene.frame.centre_x_m for p in app.editor.measure.points]
    assert got == pytest.approx(xs, abs=1.0)


def test_one_tabs_node_report_does_not_swallow_another_tabs_click(app, sockets) -> None:
    app.editor.mode.value = "draw danger polygon"
    (a, ca), (b, cb) = sockets
    _node_click(a, "/layers/zones/dz-1", _ray(app, 0.0, -2000.0, skew=0.0009), (0.5, 0.5))
    _settle(app, a, ca)
    _scene_click(b, _ray(app, 0.0, -2000.0), (0.5, 0.5))  # the same pixel in another tab: its own click
    _settle(app, b, cb)
    _scene_click(a, _ray(app, 0.0, -2000.0), (0.5, 0.5))  # tab a's own scene report: skipped
    _settle(app, a, ca)
    assert len(app.editor.corners) == 2, app.editor.corners


def test_a_click_on_a_target_in_no_flight_target_mode_adds_the_constraint_once(app, sockets) -> None:
    app.editor.mode.value = "no-flight target"
    app.editor.uav.value = "u-1"
    ws, cid = sockets[0]
    p = app.scene.anchor_point("t-3", above_m=app.scene.frame.marker_m)
    d = (p - np.asarray(EYE)) / np.linalg.norm(p - np.asarray(EYE))
    skewed = d + np.array([2e-4, -2e-4, 0.0])  # still on the marker
    _node_click(ws, "/layers/targets/markers", [float(v) for v in skewed / np.linalg.norm(skewed)], (0.7, 0.2))
    _scene_click(ws, [float(v) for v in d], (0.7, 0.2))
    _settle(app, ws, cid)
    added = [c for c in app.session.scenario.constraints if c.kind == "no_flight_target" and c.uav == "u-1"]
    assert len(added) == 1 and app.notices.last.startswith("Added no-flight target")
    assert app.editor.hint.content != "That constraint exists already."  # the click was not tried twice


NODE_DOWN = [float(v) for v in np.array([3e-4, -3e-4, -1.0]) / np.linalg.norm([3e-4, -3e-4, -1.0])]
"""Straight down as a node report has it: a pixel off the scene report's ray."""


def _above(app: ViewerApp, fid: str) -> list[float]:
    """A camera origin 3 km straight above the feature's marker (a ray from it is (0, 0, -1))."""
    p = app.scene.anchor_point(fid, above_m=0.0)
    return [float(p[0]), float(p[1]), float(p[2]) + 3000.0]


def test_a_patrol_drawn_in_quick_clicks_keeps_a_target_whose_scene_report_never_came(app, sockets) -> None:
    app.preferences.start_drawing("u-1")
    ws, cid = sockets[0]
    down, node = [0.0, 0.0, -1.0], NODE_DOWN
    # t-1's scene report was replaced in the page's throttle by t-2's: only its node report arrives
    _node_click(ws, "/layers/targets/markers", node, (0.5, 0.5), eye=_above(app, "t-1"))
    _node_click(ws, "/layers/targets/markers", node, (0.5, 0.5), eye=_above(app, "t-2"))
    _scene_click(ws, down, (0.5, 0.5), eye=_above(app, "t-2"))
    _settle(app, ws, cid)
    assert app.preferences.drawn["u-1"] == ["t-1", "t-2"], app.preferences.status.content


def test_a_path_constraint_from_two_target_clicks_leaves_nothing_half_drawn(app, sockets) -> None:
    app.editor.mode.value = "no-flight path"
    app.editor.uav.value = "u-1"
    ws, cid = sockets[0]
    down, node = [0.0, 0.0, -1.0], NODE_DOWN
    for fid in ("t-3", "t-4"):  # each click: the node report, then the scene report
        _node_click(ws, "/layers/targets/markers", node, (0.5, 0.5), eye=_above(app, fid))
        _scene_click(ws, down, (0.5, 0.5), eye=_above(app, fid))
    _settle(app, ws, cid)
    made = [c for c in app.session.scenario.constraints if c.kind == "no_flight_path" and c.uav == "u-1"]
    assert [(c.from_target, c.to_target) for c in made] == [("t-3", "t-4")]
    assert app.editor.pending is None, app.editor.hint.content  # not a new path begun at t-4


def test_a_mode_callback_that_runs_late_keeps_the_new_modes_first_click(app) -> None:
    ed = app.editor
    started, gate = threading.Event(), threading.Event()
    ed.queue.put(lambda _: (started.set(), gate.wait(10.0)), None)  # the worker is busy ...
    assert started.wait(10.0)
    ed.mode.value = "draw danger polygon"  # ... so the mode's callback waits behind it
    wait_for(lambda: ed.queue._waiting, what="the mode callback queued")
    f = app.scene.frame
    ed.click_at((f.centre_x_m + 3000.0, f.centre_y_m + 3000.0), tolerance_m=100.0)  # the first corner
    gate.set()
    ed.queue.drain()
    assert len(ed.corners) == 1 and "corner" in ed.hint.content

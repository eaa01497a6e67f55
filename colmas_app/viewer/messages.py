"""What the user is told: the shared status line, notifications, and the Problems panel.

:meth:`Notices.guard` wraps a GUI or scene callback so an exception becomes a visible message instead
of a traceback in the server log only (viser keeps running either way, but the user would see nothing).
The Problems panel lists every validation problem of the current scenario at once, each naming its
feature; the scene rings the offending features in red (:meth:`MapScene.show_problems`).

viser renders Markdown with raw HTML allowed, so every text that comes from a user or a file (file
names, feature ids, kinds, messages quoting them) goes through :func:`escape_md` before it reaches a
Markdown element: :meth:`Notices.show` escapes its whole text, problem lists escape each part, and
panels building Markdown escape what they interpolate. Notifications, labels and input values are
plain text in the browser (React escapes them) and take the text as it is.
"""

from __future__ import annotations

import functools
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

import viser

from colmas_app.errors import ColmasError, Problem

__all__ = ["Notices", "ProblemsPanel", "escape_md", "problems_markdown"]

_MARKUP = "&<>`\\*[](){}!|~$"
_LINE_START = "#-+=>"
_ESCAPES = {ord(c): f"&#{ord(c)};" for c in _MARKUP} | {ord("\n"): " ", ord("\r"): " "}

_F = TypeVar("_F", bound=Callable[..., Any])


def escape_md(text: object) -> str:
    """``text`` as literal characters in viser's Markdown: HTML and Markdown syntax become character references.

    A character reference renders as its character and starts no tag, link, emphasis or code, so
    ``<img src=x onerror=...>`` shows as those characters and runs nothing. Newlines become spaces and
    a leading ``#-+=>`` is escaped too (at a line start they make headings, lists, quotes).
    """
    out = str(text).translate(_ESCAPES)
    return f"&#{ord(out[0])};{out[1:]}" if out[:1] in _LINE_START and out else out


class Notices:
    """The status markdown (shared) and per-client notifications."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.status = server.gui.add_markdown("Ready.")
        self.last = "Ready."
        """The last message shown (tests read it)."""
        self._toasts: dict[int, Any] = {}

    def show(self, text: str, *, client: viser.ClientHandle | None = None, error: bool = False) -> None:
        """Show plain ``text`` (escaped here) in the shared status line, and as a notification to ``client`` on error."""
        self.last = text
        self.status.content = f"**Error:** {escape_md(text)}" if error else escape_md(text)
        if client is not None and error:
            # One error toast per tab: a new one replaces the last instead of piling up.
            previous = self._toasts.pop(client.client_id, None)
            if previous is not None:
                previous.remove()
            self._toasts[client.client_id] = client.add_notification("COLMAS", text, color="red",
                                                                     auto_close_seconds=8.0)

    def guard(self, func: _F) -> _F:
        """The callback, with exceptions shown as messages (to the acting client when the event names one)."""

        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return func(*args, **kwargs)
            except ColmasError as exc:
                self.show(str(exc), client=_client_of(args), error=True)
            except Exception as exc:
                traceback.print_exc()
                self.show(f"{type(exc).__name__}: {exc}", client=_client_of(args), error=True)
            return None

        return wrapper  # type: ignore[return-value]


def _client_of(args: tuple[Any, ...]) -> viser.ClientHandle | None:
    for a in args:
        client = getattr(a, "client", None)
        if isinstance(client, viser.ClientHandle):
            return client
    return None


def problems_markdown(problems: list[Problem] | tuple[Problem, ...], *, limit: int = 30) -> str:
    """A markdown list of problems, each naming its place in bold."""
    lines = [f"- **{escape_md(p.place)}**{' · ' + escape_md(p.field) if p.field else ''}: {escape_md(p.message)}"
             for p in problems[:limit]]
    if len(problems) > limit:
        lines.append(f"- … and {len(problems) - limit} more")
    return "\n".join(lines)


class ProblemsPanel:
    """Every validation problem at once."""

    def __init__(self, server: viser.ViserServer) -> None:
        with server.gui.add_folder("Problems"):
            self.text = server.gui.add_markdown("No problems.")

    def show(self, problems: tuple[Problem, ...] | list[Problem], *, applied: bool) -> None:
        if not problems:
            self.text.content = "No problems: the simulation uses this scenario."
            return
        head = (f"**{len(problems)} problem{'s' if len(problems) != 1 else ''}** "
                + ("" if applied else "(the simulation keeps the last valid scenario until they are fixed)"))
        self.text.content = head + "\n\n" + problems_markdown(problems)

"""Keyboard shortcuts in the browser: Delete, Ctrl+Z / Ctrl+Y (Cmd on a Mac), Esc.

viser sends the server no key events, so a small script runs in every tab (viser's
``RunJavascriptMessage``, replayed to tabs that join later): it maps a key to a click on the Edit
tab's button of the same action, so a shortcut does exactly what the button does, on the server,
through the same handler. Keys typed into a text or number field are left alone.
"""

from __future__ import annotations

import json

import viser
from viser import _messages

__all__ = ["SHORTCUTS", "install_shortcuts"]

SHORTCUTS: dict[str, str] = {
    "Delete": "Delete selected",
    "Backspace": "Delete selected",
    "ctrl+z": "Undo",
    "ctrl+y": "Redo",
    "ctrl+shift+z": "Redo",
    "Escape": "Deselect",
}
"""Key (with ``ctrl+`` / ``shift+`` prefixes for letters) -> the label of the button it presses."""

_JS = """
(() => {
  if (window.__colmasShortcuts) return;
  window.__colmasShortcuts = true;
  const map = %s;
  document.addEventListener("keydown", (e) => {
    const t = e.target;
    if (t && (t.isContentEditable || ["INPUT", "TEXTAREA", "SELECT"].includes(t.tagName))) return;
    let key = e.key;
    if (key.length === 1) {
      key = key.toLowerCase();
      if (e.shiftKey) key = "shift+" + key;
      if (e.ctrlKey || e.metaKey) key = "ctrl+" + key;
    }
    const label = map[key];
    if (!label) return;
    const button = [...document.querySelectorAll("button")].find(
      (b) => b.textContent.trim() === label && !b.disabled);
    if (!button) return;
    e.preventDefault();
    e.stopPropagation();
    button.click();
  }, true);
})();
"""


def install_shortcuts(server: viser.ViserServer) -> None:
    """Run the shortcut script in every tab, now and in tabs opened later."""
    source = _JS % json.dumps(SHORTCUTS)
    server.gui._websock_interface.queue_message(_messages.RunJavascriptMessage(source=source))

"""Cheap per-frame writes of scene-node properties (the streaming thread's, :mod:`explorer.scene_view`).

viser's property setters (``handle.position = …``, ``handle.vertices = …``) validate and cast every value,
compare it with ``np.allclose`` or ``np.array_equal`` and build the update message: 18–28 µs of the
interpreter's time per write on this machine, measured, against about 3 µs for queuing the message itself.
A frame of the 2-axle truck writes about 14 properties per client, 30 clients some 300 frames a second:
those checks took a third of the streaming thread's time. These functions queue the message viser's setter
would queue (the same message type, name and values, the handle's stored value updated the same way:
``tests/test_explorer_streaming.py`` compares them message for message) after one exact comparison with
the value the handle holds — a value equal to it sends nothing.

They use viser's handle state (``handle._impl``) and message classes (``viser._messages``), as
:mod:`explorer.controls` does; :data:`FAST` is ``False`` (and every write goes through viser's public setter)
if this viser has none of them.
"""

from __future__ import annotations

import numpy as np

try:
    from viser import _messages

    FAST = all(hasattr(_messages, name) for name in ("SetPositionMessage", "SetOrientationMessage",
                                                      "SceneNodeUpdateMessage"))
except ImportError:      # pragma: no cover - another viser layout: the public setters
    FAST = False


def _impl(handle):
    impl = getattr(handle, "_impl", None)
    if not FAST or impl is None or not hasattr(impl, "api") or not hasattr(impl, "props"):
        return None
    if impl.removed:
        raise RuntimeError(f"Cannot assign to a removed {type(handle).__name__}.")
    return impl


def set_position(handle, xyz) -> bool:
    """``handle.position = xyz`` (m); returns True if a message was queued (the value changed)."""
    impl = _impl(handle)
    value = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
    if impl is None:
        handle.position = value
        return True
    current = impl.position
    if current[0] == value[0] and current[1] == value[1] and current[2] == value[2]:
        return False
    current[:] = value
    impl.api._queue_scene_message(_messages.SetPositionMessage(impl.name, value))
    return True


def set_wxyz(handle, wxyz) -> bool:
    """``handle.wxyz = wxyz`` (a unit quaternion); returns True if a message was queued."""
    impl = _impl(handle)
    value = (float(wxyz[0]), float(wxyz[1]), float(wxyz[2]), float(wxyz[3]))
    if impl is None:
        handle.wxyz = value
        return True
    current = impl.wxyz
    if current[0] == value[0] and current[1] == value[1] and current[2] == value[2] and current[3] == value[3]:
        return False
    current[:] = value
    impl.api._queue_scene_message(_messages.SetOrientationMessage(impl.name, value))
    return True


def set_value(handle, name: str, value) -> bool:
    """``handle.<name> = value`` for a hashable property (a text, a tuple of floats such as ``scale``);
    returns True if a message was queued."""
    impl = _impl(handle)
    if impl is None:
        setattr(handle, name, value)
        return True
    if getattr(impl.props, name) == value:
        return False
    setattr(impl.props, name, value)
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, {name: value}))
    return True


def set_array(handle, name: str, value: np.ndarray) -> bool:
    """``handle.<name> = value`` for an array property (``vertices``, ``points``, ``colors``), cast to the
    dtype the handle holds; returns True if a message was queued (not when every value is equal)."""
    impl = _impl(handle)
    if impl is None:
        current = getattr(handle, name)
        if current.shape == np.shape(value) and np.array_equal(current, value):
            return False
        setattr(handle, name, value)
        return True
    current = getattr(impl.props, name)
    cast = np.asarray(value, dtype=current.dtype)
    if cast.shape == current.shape and np.array_equal(cast, current):
        return False
    stored = cast.copy() if cast is value else cast      # never the caller's array
    setattr(impl.props, name, stored)
    # the message gets its own copy, as viser's setter does: a later write mutates the stored array in place
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, {name: stored.copy()}))
    return True


def set_plot_data(handle, data: tuple) -> None:
    """``handle.data = data`` for a uPlot panel (a tuple of float64 arrays, the x values first): viser's setter
    casts a copy of every series first — for a marker moved 8 times a second, the whole history's arrays."""
    impl = getattr(handle, "_impl", None)
    if not FAST or impl is None or not hasattr(impl, "gui_api") or not hasattr(_messages, "GuiUpdateMessage"):
        handle.data = data
        return
    if impl.removed:
        raise RuntimeError(f"Cannot assign to a removed {type(handle).__name__}.")
    data = tuple(np.asarray(series, dtype=np.float64) for series in data)
    impl.props.data = data
    impl.gui_api._websock_interface.queue_message(_messages.GuiUpdateMessage(impl.uuid, {"data": data}))

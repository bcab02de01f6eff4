"""Driving the viser page as a person would: find GUI rows by their label, read the scene.

Facts of shared/BROWSER_TESTING.md: a GUI row's `label[for]` is the element id (may start
with a digit, so `[id="..."]`); a slider's thumb carries `aria-valuemin/max/now`; the
number box is the row's last visible input; `window.__viserMutable.nodeRefFromName[name]`
is the three.js object of a scene node.
"""

from __future__ import annotations

import math
import time
from typing import Any

CONNECTED_JS = "!document.body.innerText.includes('Connecting...')"


def open_station(context: Any, url: str) -> Any:
    """A new tab on the UI, connected, its panel drawn, the WebGL notice dismissed."""
    page = context.new_page()
    page.goto(url)
    page.wait_for_function(CONNECTED_JS, timeout=60_000)
    page.get_by_role("button", name="E-STOP", exact=True).wait_for(timeout=60_000)
    page.wait_for_function(
        "() => !!(window.__viserMutable && window.__viserMutable.nodeRefFromName['/arm/stage1'])",
        timeout=60_000,
    )
    # The software-WebGL notice covers the canvas' top-left corner.
    page.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach(b => b.click())"
    )
    return page


def element_id(page: Any, label_start: str) -> str:
    """The GUI element id of the row whose label starts with `label_start`."""
    found = page.evaluate(
        """(start) => {
            const label = Array.from(document.querySelectorAll('label'))
                .find(l => l.textContent.startsWith(start));
            return label ? label.getAttribute('for') : null;
        }""",
        label_start,
    )
    assert found, f"no GUI row labelled {label_start!r}"
    return str(found)


def sliders(page: Any) -> dict[str, dict[str, Any]]:
    """Every slider on the page by label: min, max, value, disabled (one round trip)."""
    found = page.evaluate(
        """() => {
            const out = {};
            for (const label of document.querySelectorAll('label')) {
                const id = label.getAttribute('for');
                if (!id) continue;
                const root = document.getElementById(id);
                const thumb = root && root.querySelector('[role="slider"]');
                if (!thumb) continue;
                out[label.textContent] = {
                    min: Number(thumb.getAttribute('aria-valuemin')),
                    max: Number(thumb.getAttribute('aria-valuemax')),
                    value: Number(thumb.getAttribute('aria-valuenow')),
                    disabled: thumb.getAttribute('aria-disabled') === 'true',
                };
            }
            return out;
        }"""
    )
    return dict(found)


def slider_info(page: Any, label: str) -> dict[str, Any]:
    """min, max, value and disabled of the slider labelled `label`."""
    info = sliders(page).get(label)
    assert info is not None, f"no slider labelled {label!r}"
    return info


def type_slider(page: Any, label_start: str, value: float) -> None:
    """Type `value` into the number box of the slider row labelled `label_start`."""
    row = page.locator(f'[id="{element_id(page, label_start)}"]').locator("xpath=..")
    box = row.locator("input:visible").last
    box.fill(f"{value:g}")
    box.press("Enter")


def wait_slider_enabled(page: Any, label_start: str, timeout_ms: float = 20_000) -> None:
    """Wait until the slider labelled `label_start` takes input (the page has the state
    that enables it: control held, the mode's sliders live)."""
    page.wait_for_function(
        """(start) => { const l = Array.from(document.querySelectorAll('label'))
            .find(l => l.textContent.startsWith(start));
            const s = l && document.querySelector(`[id="${l.getAttribute('for')}"] [role=slider]`);
            return !!s && s.getAttribute('aria-disabled') === 'false'; }""",
        arg=label_start,
        timeout=timeout_ms,
    )


def select(page: Any, label: str, option: str) -> None:
    """Pick `option` in the dropdown labelled `label`.

    A click that lands while the panel re-renders or a folder still opens can leave the
    list shut, so the list is opened again until the option shows (a few tries), and the
    pick is checked in the box.
    """
    box = page.locator(f'[id="{element_id(page, label)}"]')
    wanted = page.get_by_role("option", name=option, exact=True).first
    for _ in range(4):
        box.click()
        try:
            wanted.wait_for(state="visible", timeout=5_000)
        except Exception:  # the list did not open: shut whatever opened and try again
            page.keyboard.press("Escape")
            continue
        wanted.click()
        break
    page.wait_for_function(
        """([id, want]) => {
            const e = document.getElementById(id); return !!e && e.value === want; }""",
        arg=[element_id(page, label), option],
        timeout=20_000,
    )


def is_disabled(page: Any, label: str) -> bool:
    """Whether the input labelled `label` is disabled."""
    return bool(page.locator(f'[id="{element_id(page, label)}"]').is_disabled())


def button(page: Any, name: str) -> Any:
    return page.get_by_role("button", name=name, exact=True)


def node_pose(page: Any, name: str) -> tuple[list[float], list[float]] | None:
    """(position, quaternion xyzw) of scene node `name` in its parent, or None."""
    pose = page.evaluate(
        """(name) => {
            const o = window.__viserMutable.nodeRefFromName[name];
            if (!o) return null;
            return [[o.position.x, o.position.y, o.position.z],
                    [o.quaternion.x, o.quaternion.y, o.quaternion.z, o.quaternion.w]];
        }""",
        name,
    )
    return None if pose is None else (pose[0], pose[1])


def wait_node_moved(
    page: Any, name: str, before: tuple[list[float], list[float]], *, timeout_s: float
) -> tuple[list[float], list[float]]:
    """Wait until node `name` is at another pose than `before` (by 1e-3)."""
    deadline = time.monotonic() + timeout_s
    while True:
        pose = node_pose(page, name)
        assert pose is not None
        now, then = pose[0] + pose[1], before[0] + before[1]
        moved = max(abs(a - b) for a, b in zip(now, then, strict=True))
        if moved > 1e-3:
            return pose
        if time.monotonic() > deadline:
            raise AssertionError(f"{name} did not move in the browser within {timeout_s} s")
        time.sleep(0.1)


def screen_point(page: Any, name: str, local: tuple[float, float, float]) -> tuple[float, float]:
    """Where the point `local` of node `name` is drawn on the page (CSS pixels)."""
    x, y = page.evaluate(
        """([name, x, y, z]) => {
            const m = window.__viserMutable;
            const o = m.nodeRefFromName[name];
            o.updateWorldMatrix(true, false);
            const v = o.localToWorld(m.camera.position.clone().set(x, y, z)).project(m.camera);
            const r = m.canvas.getBoundingClientRect();
            return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
        }""",
        [name, *local],
    )
    return float(x), float(y)


def drag_gizmo_axis(
    page: Any, name: str, *, axis: int, gizmo_px: float, drag_px: float, steps: int = 2
) -> None:
    """Drag the translate arrow `axis` (0 x, 1 y, 2 z) of gizmo `name` by `drag_px` pixels.

    gizmo_px: the gizmo's size on screen (its `scale` with `fixed=True`). Each mouse step
    costs seconds under software WebGL: keep `steps` small.
    """
    unit = [0.0, 0.0, 0.0]
    unit[axis] = 1.0
    cx, cy = screen_point(page, name, (0.0, 0.0, 0.0))
    ex, ey = screen_point(page, name, (unit[0], unit[1], unit[2]))
    norm = math.hypot(ex - cx, ey - cy)
    dx, dy = (ex - cx) / norm, (ey - cy) / norm
    grab = (cx + dx * 0.7 * gizmo_px, cy + dy * 0.7 * gizmo_px)
    page.mouse.move(*grab)
    page.mouse.down()
    page.mouse.move(grab[0] + dx * drag_px, grab[1] + dy * drag_px, steps=steps)
    page.mouse.up()


def click_group(page: Any, label: str, option: str) -> None:
    """Click button `option` of the button group labelled `label`."""
    # A group's label names no element of its own: its row is the label's flex row.
    row = page.locator(
        f"xpath=//label[normalize-space()='{label}']"
        "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]"
    )
    row.get_by_role("button", name=option, exact=True).click()


def side_on_alignment(page: Any) -> float:
    """|cos| of the angle between the page camera's view direction and the normal of the
    arm's vertical plane (the mast's axis and the gripper): 1 when seen square to it."""
    return float(
        page.evaluate(
            """() => {
            const m = window.__viserMutable, V = m.camera.position.constructor;
            const at = (name) => m.nodeRefFromName[name].getWorldPosition(new V());
            const top = at('/arm/mast'), bottom = at('/arm/stage1'), tip = at('/arm/gripper');
            const down = bottom.clone().sub(top), out = tip.clone().sub(top);
            const normal = new V().crossVectors(down, out).normalize();
            const view = m.camera.getWorldDirection(new V());
            return Math.abs(view.dot(normal));
        }"""
        )
    )

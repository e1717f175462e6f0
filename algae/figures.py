"""Figures for the reports, drawn with matplotlib from the pipeline's artifacts only."""

from __future__ import annotations

import functools
import io
from collections.abc import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from algae.domains.base import Scene, drawn_color

_PNG = {"metadata": {"Software": None}, "dpi": 110}


def png_bytes(figure) -> bytes:
    """The figure as PNG, closed afterwards; written later with the outputs it belongs to."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", **_PNG)
    plt.close(figure)
    return buffer.getvalue()


def iterative_figure(title: str, curves: dict[str, list[dict[str, float]]]):
    """Normalized reward after each iteration, one line per method, standard-error bars."""
    figure, axis = plt.subplots(figsize=(5, 3.4))
    for method, points in curves.items():
        x = np.arange(len(points))
        axis.errorbar(
            x,
            [p["mean"] for p in points],
            yerr=[p["se"] for p in points],
            marker="o",
            capsize=3,
            label=method,
        )
    axis.set_xlabel("iteration (features added)")
    axis.set_ylabel("normalized true reward")
    axis.set_ylim(0, 1.05)
    axis.set_xticks(range(max(len(p) for p in curves.values())))
    axis.set_title(title)
    axis.legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    return figure


def _draw_grid(axis, scene: Scene, path: np.ndarray, title: str, color: str) -> None:
    width, height = int(scene.layout["width"]), int(scene.layout["height"])
    axis.set_xlim(-0.5, width - 0.5)
    axis.set_ylim(height - 0.5, -0.5)
    axis.set_xticks(range(width))
    axis.set_yticks(range(height))
    axis.grid(True, color="#eeeeee")
    axis.set_aspect("equal")
    for o in scene.objects:
        x, y = o.position
        axis.add_patch(
            plt.Rectangle((x - 0.45, y - 0.45), 0.9, 0.9, alpha=0.5, color=drawn_color(o.color))
        )
        axis.text(x, y + 0.3, o.type, ha="center", fontsize=6)
    axis.text(*scene.start, "S", ha="center", va="center", fontsize=9, weight="bold")
    axis.text(*scene.goal, "G", ha="center", va="center", fontsize=9, weight="bold")
    jitter = np.linspace(-0.12, 0.12, len(path))[:, None]
    axis.plot(
        path[:, 0] + jitter[:, 0],
        path[:, 1] + jitter[:, 0],
        "-o",
        color=color,
        markersize=3,
        linewidth=1.5,
    )
    axis.set_title(title, fontsize=8)


def _draw_mobile(axis, scene: Scene, path: np.ndarray, title: str, color: str) -> None:
    """Spot from above: the body's path (solid) and the hand's (dashed), the objects with the
    height of their tops, and start and goal."""
    for o in scene.objects:
        x, y, z = o.position
        axis.scatter([x], [y], s=60, color=drawn_color(o.color), edgecolor="black")
        axis.text(x, y + 0.12, f"{o.type.replace('_', ' ')} ({z:.2f} m)", ha="center", fontsize=5)
    axis.plot(path[:, 0], path[:, 1], "-o", color=color, markersize=3, linewidth=1.5)
    axis.plot(path[:, 3], path[:, 4], "--", color=color, linewidth=1.0, alpha=0.7)
    for body, hand in zip(path[:, 0:2], path[:, 3:5], strict=True):
        axis.plot(*zip(body, hand, strict=True), color=color, linewidth=0.5, alpha=0.4)
    axis.text(*scene.start[:2], "S", ha="center", va="center", fontsize=9, weight="bold")
    axis.text(*scene.goal[:2], "G", ha="center", va="center", fontsize=9, weight="bold")
    axis.set_aspect("equal")
    axis.grid(True, color="#eeeeee")
    axis.tick_params(labelsize=5)
    axis.set_title(title, fontsize=8)


def _arm_bounds(scene: Scene, paths: Sequence[np.ndarray]) -> np.ndarray:
    """(3, 2) axis limits that hold every path's end effector and every object, from the table
    top up, so that all panels of a figure share one frame."""
    from algae.domains.jaco_states import EE_POSITION

    top = float(scene.layout.get("table_top", 0.625))
    points = np.vstack(
        [p[:, EE_POSITION] for p in paths]
        + [np.array([o.position for o in scene.objects if o.type != "table"]).reshape(-1, 3)]
    )
    low, high = points.min(axis=0) - 0.1, points.max(axis=0) + 0.1
    low[2], high[2] = top, max(high[2], top + 0.3)
    return np.stack([low, high], axis=1)


def _draw_arm(
    axis, scene: Scene, path: np.ndarray, title: str, color: str, bounds: np.ndarray
) -> None:
    """The end effector's path in 3D over the table, with the objects and start and goal."""
    from algae.domains.jaco_states import EE_POSITION

    ee = path[:, EE_POSITION]
    top = float(scene.layout.get("table_top", 0.625))
    xs, ys = np.meshgrid(bounds[0], bounds[1])
    axis.plot_surface(xs, ys, np.full_like(xs, top), color="#8c564b", alpha=0.15)
    for o in scene.objects:
        if o.type == "table":
            continue
        axis.scatter(*o.position, s=60, color=drawn_color(o.color), depthshade=False)
        axis.text(*o.position, f" {o.type}", fontsize=6)
    axis.plot(ee[:, 0], ee[:, 1], ee[:, 2], "-o", color=color, markersize=2, linewidth=1.5)
    axis.text(*scene.start, "S", fontsize=8, weight="bold")
    axis.text(*scene.goal, "G", fontsize=8, weight="bold")
    axis.set_xlim(*bounds[0])
    axis.set_ylim(*bounds[1])
    axis.set_zlim(*bounds[2])
    axis.set_xlabel("x", fontsize=6)
    axis.set_ylabel("y", fontsize=6)
    axis.tick_params(labelsize=5)
    axis.view_init(elev=35, azim=-60)
    axis.set_title(title, fontsize=8)


def _draw_frame(axis, scene: Scene, path: np.ndarray, what: str) -> None:
    """The arm at the path's middle waypoint, rendered by PyBullet's TinyRenderer."""
    from algae.domains.jaco_world import render_poses

    (frame,) = render_poses(scene, [path[len(path) // 2, :7]], width=400, height=300)
    axis.imshow(frame)
    axis.set_axis_off()
    axis.set_title(f"{what}, halfway (PyBullet)", fontsize=8)


def training_scene_figure(
    scene: Scene, demo: np.ndarray, plans: Sequence[np.ndarray], captions: Sequence[str]
):
    """The demonstration beside the optimized trajectory of every iteration (captioned, e.g.
    with its true reward): on the grid, as the arm's end-effector path in 3D, or Spot from
    above."""
    panels = [(demo, "demonstration", "black")] + [
        (plan, f"iteration {k}: {caption}", "#1f77b4")
        for k, (plan, caption) in enumerate(zip(plans, captions, strict=True))
    ]
    return paths_figure(scene, panels, f"{scene.domain} / {scene.scenario}")


def paths_figure(
    scene: Scene,
    panels: Sequence[tuple[np.ndarray, str, str]],
    title: str,
    first: str = "demonstration",
):
    """One panel per (path, caption, colour) in one scene: on the grid, as the arm's
    end-effector path in 3D (after a PyBullet frame of the arm halfway along the first path,
    which `first` names), or Spot from above."""
    count = len(panels)
    paths = [path for path, _, _ in panels]
    if scene.kind == "arm":
        figure = plt.figure(figsize=(3.0 * (count + 1), 3.0))
        _draw_frame(figure.add_subplot(1, count + 1, 1), scene, paths[0], first)
        axes = [figure.add_subplot(1, count + 1, i + 2, projection="3d") for i in range(count)]
        draw: Callable[..., None] = functools.partial(_draw_arm, bounds=_arm_bounds(scene, paths))
    elif scene.kind == "mobile":
        figure, axes = plt.subplots(1, count, figsize=(2.8 * count, 2.9), sharex=True, sharey=True)
        draw = _draw_mobile
    else:
        figure, axes = plt.subplots(1, count, figsize=(2.4 * count, 2.7))
        draw = _draw_grid
    for axis, (path, caption, color) in zip(np.atleast_1d(axes), panels, strict=True):
        draw(axis, scene, path, caption, color)
    figure.suptitle(title, fontsize=9)
    _row_layout(figure)
    return figure


#: The margins around a row of panels, in inches: room for tick labels left of and below
#: the panels, for each panel's title and the figure's above them, and between panels.
ROW_MARGINS = {"left": 0.45, "right": 0.1, "bottom": 0.4, "top": 0.55, "gap": 0.5}


def _row_layout(figure) -> None:
    """Place the figure's row of panels with fixed margins (ROW_MARGINS) rather than by
    tight_layout, which draws the figure once more to measure every text: a third of a
    figure's time, and the report draws one per training scene and seed."""
    count = len(figure.axes)
    width, height = figure.get_size_inches()
    margins = ROW_MARGINS
    panel_width = (
        width - margins["left"] - margins["right"] - (count - 1) * margins["gap"]
    ) / count
    figure.subplots_adjust(
        left=margins["left"] / width,
        right=1 - margins["right"] / width,
        bottom=margins["bottom"] / height,
        top=1 - margins["top"] / height,
        wspace=margins["gap"] / panel_width,
    )

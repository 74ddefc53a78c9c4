"""Plots of tables, rendered headless (matplotlib's Agg backend) and written atomically.

- :func:`action_grid_heatmap` — one value per (cell, action) of a grid world, each cell cut
  into four triangles pointing the way each action goes (the figures of Cruz et al.'s talk:
  Q-values, softmax values, probability of success, number of transitions).
- :func:`agreement_scatter` — estimates against a reference, one point per state–action pair.
- :func:`q_value_lines`, :func:`q_value_bars`, :func:`episode_length_bars`,
  :func:`state_graph` — the pet robot's figures (Castro-González et al., Fig. 1, 2, 3, 5, 6).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # headless: no display, same pixels everywhere

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from xar_pipeline._files import write_atomic  # noqa: E402

Cell = tuple[int, int]
#: The triangle of a cell that each compass direction fills (unit cell, y down).
TRIANGLES = {
    "south": ((0, 1), (1, 1), (0.5, 0.5)),
    "north": ((0, 0), (1, 0), (0.5, 0.5)),
    "east": ((1, 0), (1, 1), (0.5, 0.5)),
    "west": ((0, 0), (0, 1), (0.5, 0.5)),
}
#: Where each triangle's number goes, relative to the cell's corner.
LABEL_AT = {"south": (0.5, 0.8), "north": (0.5, 0.2), "east": (0.8, 0.5), "west": (0.2, 0.5)}
SPECIAL_COLORS = {"goal": "#3a9a3a", "aversive": "#c83232", "wall": "#555555"}


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write a figure as PNG atomically and close it."""
    try:
        return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi,
                                                          bbox_inches="tight"))
    finally:
        plt.close(fig)


def action_grid_heatmap(values: np.ndarray, directions: Sequence[str], path: str | Path, *,
                        title: str, value_range: tuple[float, float], cmap: str = "viridis",
                        number_format: str = "{:.2f}", colorbar_label: str = "",
                        special: Mapping[Cell, str] | None = None,
                        marks: Mapping[Cell, str] | None = None) -> Path:
    """Draw ``values[y, x, a]`` as a grid of cells cut into one triangle per action.

    Parameters
    ----------
    values
        ``(height, width, n_actions)``; NaN triangles (never tried) are drawn light grey with
        no number.
    directions
        The compass direction (``south``, ``north``, ``east``, ``west``) of each action.
    path
        The PNG to write.
    title, colorbar_label
        Texts of the figure.
    value_range
        ``(low, high)`` of the colour scale, so that figures of one quantity compare.
    cmap, number_format
        Colour map, and how each triangle's number is written (None: no numbers).
    special
        Cells drawn whole in one colour with their kind written in: ``"goal"``,
        ``"aversive"``, ``"wall"``.
    marks
        Short labels put in a cell's corner, e.g. ``{(0, 0): "start"}``.

    Returns
    -------
    Path
        ``path``, written.
    """
    height, width, _ = values.shape
    special, marks = dict(special or {}), dict(marks or {})
    norm = Normalize(*value_range)
    colormap = plt.get_cmap(cmap)
    polygons, colors, labels = _action_triangles(values, directions, special,
                                                 lambda value: colormap(norm(value)),
                                                 number_format)
    cell_inches = 1.5 if width <= 6 else 0.6
    fig, ax = plt.subplots(figsize=(width * cell_inches + 1.6, height * cell_inches + 0.9))
    ax.add_collection(PolyCollection(polygons, facecolors=colors, edgecolors="white",
                                     linewidths=0.8))
    _draw_special_cells(ax, special)
    size = 8 if width <= 6 else 5
    for lx, ly, text, color in labels:
        ax.text(lx, ly, text, ha="center", va="center", fontsize=size, color=color)
    _draw_marks(ax, marks)
    _grid_axes(ax, width, height)
    ax.set_title(title, fontsize=11)
    bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=colormap), ax=ax, shrink=0.85)
    bar.set_label(colorbar_label)
    return save_figure(fig, path)


def _action_triangles(values: np.ndarray, directions: Sequence[str], special: Mapping[Cell, str],
                      shade_of: Callable[[float], tuple], number_format: str | None
                      ) -> tuple[list, list, list]:
    """The triangle of every (cell, action) outside ``special`` cells: its corners, its
    colour (light grey where the value is NaN) and, where it has a value and numbers are
    asked for, its number as ``(x, y, text, text colour)``."""
    height, width, _ = values.shape
    polygons, colors, labels = [], [], []
    for y in range(height):
        for x in range(width):
            if (x, y) in special:
                continue
            for a, direction in enumerate(directions):
                value = values[y, x, a]
                polygons.append([(x + cx, y + cy) for cx, cy in TRIANGLES[direction]])
                colors.append("#e6e6e6" if np.isnan(value) else shade_of(value))
                if not np.isnan(value) and number_format:
                    lx, ly = LABEL_AT[direction]
                    labels.append((x + lx, y + ly, number_format.format(value),
                                   _text_color_on(shade_of(value))))
    return polygons, colors, labels


def _text_color_on(shade: tuple) -> str:
    """White on a dark shade, black on a light one (dark: luma, ITU-R BT.601, under 1/2)."""
    dark = 0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2] < 0.5
    return "white" if dark else "black"


def _draw_special_cells(ax, special: Mapping[Cell, str]) -> None:
    """Each special cell filled whole in the colour of its kind, the kind written in."""
    for (x, y), kind in special.items():
        ax.add_patch(plt.Rectangle((x, y), 1, 1, color=SPECIAL_COLORS[kind]))
        ax.text(x + 0.5, y + 0.5, kind, ha="center", va="center", color="white",
                fontsize=10, fontweight="bold")


def _draw_marks(ax, marks: Mapping[Cell, str]) -> None:
    """Each mark in the top-left corner of its cell, on a white box."""
    for (x, y), text in marks.items():
        ax.text(x + 0.04, y + 0.04, text, ha="left", va="top", fontsize=7, color="black",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


def _grid_axes(ax, width: int, height: int) -> None:
    """Axes that show a ``width`` x ``height`` grid: one tick per cell, its lines drawn."""
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)  # y grows downwards, as in the grid world
    ax.set_aspect("equal")
    ax.set_xticks([i + 0.5 for i in range(width)], [str(i) for i in range(width)])
    ax.set_yticks([i + 0.5 for i in range(height)], [str(i) for i in range(height)])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.tick_params(length=0)
    for i in range(width + 1):
        ax.axvline(i, color="black", linewidth=1)
    for i in range(height + 1):
        ax.axhline(i, color="black", linewidth=1)


def agreement_scatter(reference: np.ndarray, estimates: Mapping[str, np.ndarray],
                      path: str | Path, *, title: str, reference_label: str,
                      value_label: str = "estimate") -> Path:
    """Each estimate against ``reference``, one point per finite pair, with the diagonal.

    The axes span [0, 1] (the probabilities this is drawn for).
    """
    fig, ax = plt.subplots(figsize=(4.6, 4.4))
    ax.plot([0, 1], [0, 1], color="grey", linewidth=1, linestyle="--", label="agreement")
    for (name, estimate), marker in zip(estimates.items(), "os^vD"):
        keep = np.isfinite(reference) & np.isfinite(estimate)
        ax.scatter(reference[keep], estimate[keep], s=22, marker=marker, alpha=0.75, label=name)
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.set_aspect("equal")
    ax.set_xlabel(reference_label)
    ax.set_ylabel(value_label)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


# -- the pet robot (Castro-González et al.): Q-value curves and bars, session lengths, graphs --

#: One colour per action, in the order of an MDP's action names (play / charge; follow /
#: shake / turn), the same in every figure of a run.
ACTION_COLORS = ("#1f77b4", "#d62728", "#2ca02c")


def q_value_lines(panels: Sequence[tuple[str, Sequence[str], np.ndarray]],
                  action_names: Sequence[str], path: str | Path, *, title: str) -> Path:
    """Q-values along a row of states, one line per action and one panel per group of states
    (the paper's Fig. 2: battery levels P9..P0 while playing, C9..C0 while charging).

    Parameters
    ----------
    panels
        ``(panel title, state names, values)`` with ``values`` of shape ``(n_states,
        n_actions)``; a NaN row is a state never visited, shaded grey and left out of the lines.
    action_names
        The legend, one per column of ``values``.
    path
        The PNG to write.
    title
        Above all panels.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8), squeeze=False,
                             sharey=True)
    for ax, (panel_title, names, values) in zip(axes[0], panels):
        x = np.arange(len(names))
        for a, name in enumerate(action_names):
            ax.plot(x, values[:, a], marker="o", color=ACTION_COLORS[a], label=name)
        unvisited = np.isnan(values).all(axis=1)
        for i in np.flatnonzero(unvisited):
            ax.axvspan(i - 0.5, i + 0.5, color="#e6e6e6", zorder=0)
        if unvisited.any():
            ax.text(0.98, 0.04, "grey: never visited", transform=ax.transAxes, ha="right",
                    fontsize=8, color="#555555")
        ax.set_xticks(x, names)
        ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_title(panel_title, fontsize=10)
        ax.set_xlabel("state")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("Q(s, a)")
    axes[0][0].legend(fontsize=9, loc="lower left")
    fig.suptitle(title, fontsize=11)
    return save_figure(fig, path)


def q_value_bars(values: np.ndarray, state_names: Sequence[str], action_names: Sequence[str],
                 path: str | Path, *, title: str, sequence: Sequence[str] = (),
                 loop_to: int | None = None) -> Path:
    """Q-values as bars grouped by state, one bar per action, and beside them a favourite
    sequence of states (the paper's Fig. 6).

    Parameters
    ----------
    values
        ``(n_states, n_actions)``; NaN for an action not allowed in a state or never tried
        there (a grey cross instead of a bar).
    state_names, action_names
        Tick labels and legend.
    path
        The PNG to write.
    title
        Of the bar chart.
    sequence
        State names in order, drawn top to bottom as a chain of arrows.
    loop_to
        The index in ``sequence`` of the state the last one leads back to (an arrow up).
    """
    fig, (ax, chain) = plt.subplots(1, 2, figsize=(9.2, 3.8),
                                    gridspec_kw={"width_ratios": [2.3, 1]})
    n_actions = len(action_names)
    width = 0.8 / n_actions
    x = np.arange(len(state_names))
    for a, name in enumerate(action_names):
        at = x + (a - (n_actions - 1) / 2) * width
        known = ~np.isnan(values[:, a])
        # An edge, so that a Q-value of 0 shows as a flat bar, unlike one that is not there.
        ax.bar(at[known], values[known, a], width, color=ACTION_COLORS[a], label=name,
               edgecolor=ACTION_COLORS[a], linewidth=1.5)
        ax.scatter(at[~known], np.zeros((~known).sum()), marker="x", color="#999999", s=18,
                   zorder=3, label="not allowed or never tried" if a == 0 else None)
    ax.set_xticks(x, [n.replace(" ", "\n", 1) for n in state_names], fontsize=8)
    ax.set_ylabel("Q(s, a)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, title="action", title_fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    chain.axis("off")
    chain.set_title("favourite sequence", fontsize=10)
    steps = list(sequence)
    if steps:
        ys = np.linspace(0.9, 0.1, len(steps))
        for i, (name, y) in enumerate(zip(steps, ys)):
            chain.text(0.5, y, name, ha="center", va="center", fontsize=9,
                       bbox={"boxstyle": "round,pad=0.4", "fc": "#f3f3f3", "ec": "#555555"})
            if i + 1 < len(steps):
                chain.annotate("", xy=(0.5, ys[i + 1] + 0.05), xytext=(0.5, y - 0.05),
                               arrowprops={"arrowstyle": "->", "color": "#333333"})
        if loop_to is not None and len(steps) > 1:
            chain.annotate("", xy=(0.86, ys[loop_to]), xytext=(0.86, ys[-1]),
                           arrowprops={"arrowstyle": "->", "color": "#333333",
                                       "connectionstyle": "arc3,rad=0.5"})
    chain.set_xlim(0, 1)
    chain.set_ylim(0, 1)
    return save_figure(fig, path)


def episode_length_bars(lengths: Mapping[str, Sequence[Sequence[float]]],
                        session_names: Sequence[str], path: str | Path, *, title: str,
                        value_label: str) -> Path:
    """Mean episode length per session, one group of bars per user, with every episode as a
    dot and the standard error as a bar (the paper's Fig. 5).

    Parameters
    ----------
    lengths
        ``{user: [episode lengths of session 0, of session 1, ...]}``.
    session_names
        One per session, the legend.
    path
        The PNG to write.
    title, value_label
        The title and the y axis.
    """
    fig, ax = plt.subplots(figsize=(1.9 * len(lengths) + 2.5, 3.9))
    n = len(session_names)
    width = 0.8 / n
    rng = np.random.default_rng(0)  # only spreads the dots sideways
    colors = plt.get_cmap("Greys")(np.linspace(0.35, 0.75, max(n - 1, 1)))
    for u, sessions in enumerate(lengths.values()):
        for k, episodes in enumerate(sessions):
            episodes = np.asarray(episodes, dtype=float)
            xpos = u + (k - (n - 1) / 2) * width
            mean = episodes.mean() if episodes.size else 0.0
            error = episodes.std(ddof=1) / np.sqrt(episodes.size) if episodes.size > 1 else 0.0
            color = "#ff7f0e" if k == n - 1 else colors[min(k, len(colors) - 1)]
            ax.bar(xpos, mean, width * 0.95, yerr=error, capsize=3, color=color,
                   label=session_names[k] if u == 0 else None)
            ax.scatter(xpos + rng.uniform(-0.25, 0.25, episodes.size) * width, episodes,
                       s=9, color="black", alpha=0.6, zorder=3)
    ax.set_xticks(np.arange(len(lengths)), [f"user {name}" for name in lengths])
    ax.set_ylabel(value_label)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path)


def state_graph(graph, positions: Mapping, path: str | Path, *, title: str,
                action_names: Sequence[str], label: Callable[[object], str],
                end: tuple[str, tuple[float, float]] | None = None, edge_labels: bool = True,
                figsize: tuple[float, float] = (8.0, 4.5), node_size: int = 1600) -> Path:
    """A world model drawn as its states and one coloured arrow per (state, action, next
    state) edge, as wide as the edge is probable (the paper's Fig. 1 and Fig. 3).

    Parameters
    ----------
    graph
        A world model (``networkx.MultiDiGraph``, edges keyed by action name, with ``prob``
        and ``terminated``).
    positions
        ``{state: (x, y)}`` for every node.
    path
        The PNG to write.
    title
        Of the figure.
    action_names
        The edge keys, in the order of :data:`ACTION_COLORS`.
    label
        The text of each node.
    end
        ``(text, (x, y))``: draw the edges that end the episode to a node of their own there
        (the same state as the start, drawn twice so that the arrows back do not pile up on
        it); None draws them to their state.
    edge_labels
        Write each edge's probability beside it.
    figsize, node_size
        Of the figure (inches) and of each node (points squared).
    """
    import networkx as nx

    drawn, places, names = _graph_to_draw(graph, positions, label, end)
    fig, ax = plt.subplots(figsize=figsize)
    nx.draw_networkx_nodes(drawn, places, node_size=node_size, node_color="#f3f3f3",
                           edgecolors="#555555", ax=ax)
    nx.draw_networkx_labels(drawn, places, names, font_size=8, ax=ax)
    _draw_edges(ax, drawn, places, action_names, node_size, edge_labels)
    for a, name in enumerate(action_names):  # the legend: one line of each action's colour
        ax.plot([], [], color=ACTION_COLORS[a], label=name)
    ax.legend(fontsize=8, loc="upper right", title="action (width: probability)",
              title_fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.axis("off")
    ax.margins(0.1)
    return save_figure(fig, path)


def _graph_to_draw(graph, positions: Mapping, label: Callable[[object], str],
                   end: tuple[str, tuple[float, float]] | None):
    """``(graph, positions, node texts)`` as :func:`state_graph` draws them: with ``end``,
    every edge that ends the episode redirected to a node ``"end"`` of its own."""
    import networkx as nx

    drawn = nx.MultiDiGraph()
    places = dict(positions)
    names = {n: label(n) for n in graph.nodes}
    drawn.add_nodes_from(graph.nodes)
    for u, v, key, data in graph.edges(keys=True, data=True):
        if end is not None and data.get("terminated"):
            v = "end"
        drawn.add_edge(u, v, key=key, **data)
    if end is not None and any(v == "end" for _, v in drawn.edges()):
        names["end"], places["end"] = end
    return drawn, places, names


def _draw_edges(ax, drawn, places: Mapping, action_names: Sequence[str], node_size: int,
                edge_labels: bool) -> None:
    """Each edge an arrow in its action's colour, as wide as it is probable, with its
    probability written beside it if ``edge_labels``."""
    import networkx as nx

    for u, v, key, data, style in _bent_edges(drawn, action_names):
        color = ACTION_COLORS[action_names.index(key)]
        nx.draw_networkx_edges(drawn, places, edgelist=[(u, v)], edge_color=color,
                               width=0.6 + 2.4 * data["prob"], arrows=True, arrowstyle="-|>",
                               arrowsize=10, node_size=node_size, connectionstyle=style, ax=ax)
        if edge_labels:
            nx.draw_networkx_edge_labels(drawn, places, {(u, v): f"{data['prob']:.2f}"},
                                         font_size=7, font_color=color, label_pos=0.3,
                                         connectionstyle=style, ax=ax,
                                         bbox={"fc": "white", "ec": "none", "alpha": 0.8,
                                               "pad": 0.1})


def _bent_edges(drawn, action_names: Sequence[str]):
    """Every edge ``(u, v, key, data, connectionstyle)``, in a fixed order (by state names,
    then action)."""
    # Edges between the same two states bend by different amounts, so that none hides another.
    seen: dict[tuple, int] = {}
    for u, v, key, data in sorted(drawn.edges(keys=True, data=True),
                                  key=lambda e: (str(e[0]), str(e[1]), action_names.index(e[2]))):
        pair = tuple(sorted((str(u), str(v))))
        rank = seen[pair] = seen.get(pair, -1) + 1
        yield u, v, key, data, f"arc3,rad={0.12 + 0.14 * rank}"

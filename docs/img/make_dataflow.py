"""Draw ``docs/img/dataflow.png``: the data flow of one agent step and its components.

Run ``python docs/img/make_dataflow.py`` (needs the ``viz`` extra: matplotlib) after changing
the picture; the PNG is committed so the site builds without matplotlib.
"""

from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).resolve().parent / "dataflow.png"

# (key, x, y, title, detail, colour): the step top to bottom, the models on the left
BOXES = [
    (
        "obs",
        5.0,
        11.0,
        "Observation",
        "rgb, depth, intrinsics,\ncam2world, base2world, t",
        "#dfe7f2",
    ),
    ("perc", 5.0, 9.5, "perceive", "detect(target, stairs, person)\nembed image", "#fde9c9"),
    (
        "people",
        8.9,
        8.0,
        "PeopleMonitor (tracking)",
        "tracks, predictions, layers\nthreats, step-aside cell",
        "#f6d2d2",
    ),
    (
        "map",
        5.0,
        8.0,
        "FloorMap + FloorOverlays (maps)",
        "objects, semantic, traversable\nblocked, near, walked, trail",
        "#d8efd8",
    ),
    (
        "mode",
        5.0,
        6.4,
        "mode table (ZondaAgent)",
        "SPIN -> EXPLORE | APPROACH -> VERIFY -> STOP\nno frontier -> CROSS_FLOOR -> EXPLORE",
        "#eeeeee",
    ),
    (
        "select",
        1.1,
        4.7,
        "CandidateSelector (verify)",
        "views, candidates, retries\nviewing cell, verdict",
        "#e6dcf2",
    ),
    (
        "search",
        5.0,
        4.7,
        "FloorSearch (topology)",
        "frontiers, budget, stair look\nfloor done, when to cross",
        "#e6dcf2",
    ),
    (
        "cross",
        8.9,
        4.7,
        "CrossFloorPlanner (topology)",
        "stairs, traversal, panorama\nfloor graph",
        "#e6dcf2",
    ),
    (
        "nav",
        5.0,
        2.85,
        "Navigator (control)",
        "planning mask, path cache, A*\ndiscrete or MPPI follower, stuck",
        "#fde9c9",
    ),
    ("act", 5.0, 1.2, "Action", "DiscreteAction | VelocityCommand", "#dfe7f2"),
]
WIDE = {"mode": 5.4, "map": 3.9, "select": 3.3, "search": 3.3, "cross": 3.3}
MODELS = [
    ("det", 0.9, 10.3, "ObjectDetector\nImageTextEmbedder\nRoomPrior", "perc"),
    ("vlm", 0.9, 6.4, "TargetVerifier\nFloorReasoner", "mode"),
]
ARROWS = [
    ("obs", "perc"),
    ("perc", "map"),
    ("perc", "people"),
    ("people", "map"),
    ("map", "mode"),
    ("mode", "select"),
    ("mode", "search"),
    ("mode", "cross"),
    ("select", "nav"),
    ("search", "nav"),
    ("cross", "nav"),
    ("nav", "act"),
]


def main() -> Path:
    """Draw the picture and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    fig, ax = plt.subplots(figsize=(10.0, 9.6), dpi=110)
    ax.set_xlim(-1.0, 11.0)
    ax.set_ylim(0.4, 11.8)
    ax.axis("off")
    width, height = 3.3, 1.05
    centres = {}
    for key, x, y, title, detail, colour in BOXES:
        w = WIDE.get(key, width)
        ax.add_patch(
            FancyBboxPatch(
                (x - w / 2, y - height / 2),
                w,
                height,
                boxstyle="round,pad=0.05",
                facecolor=colour,
                edgecolor="#444444",
                linewidth=1.0,
            )
        )
        ax.text(x, y + 0.22, title, ha="center", va="center", fontsize=10.5, weight="bold")
        ax.text(x, y - 0.18, detail, ha="center", va="center", fontsize=8.0, linespacing=1.2)
        centres[key] = (x, y, w)
    for _key, x, y, text, target in MODELS:
        ax.text(
            x,
            y,
            text,
            ha="center",
            va="center",
            fontsize=8.5,
            style="italic",
            bbox={
                "boxstyle": "round,pad=0.4",
                "facecolor": "white",
                "edgecolor": "#888888",
                "linestyle": "--",
            },
        )
        tx, ty, tw = centres[target]
        ax.annotate(
            "",
            xy=(tx - tw / 2 - 0.05, ty),
            xytext=(x + 0.85, y),
            arrowprops={"arrowstyle": "->", "color": "#888888", "linestyle": "--"},
        )
    for src, dst in ARROWS:
        sx, sy, sw = centres[src]
        dx, dy, dw = centres[dst]
        if abs(sy - dy) <= 0.1:  # side by side: from edge to edge
            direction = 1.0 if dx > sx else -1.0
            start = (sx + direction * sw / 2, sy)
            end = (dx - direction * dw / 2, dy)
        else:
            start = (sx + 0.35 * (dx - sx) / max(abs(dx - sx), 1.0), sy - height / 2 - 0.05)
            end = (dx, dy + height / 2 + 0.05)
        ax.annotate("", xy=end, xytext=start, arrowprops={"arrowstyle": "-|>", "color": "#333333"})
    # the people's layers go around the mode table straight to the navigator; the map's
    # planning mask too
    tx, ty, _ = centres["people"]
    nx, ny, nw = centres["nav"]
    ax.annotate(
        "",
        xy=(nx + nw / 2 + 0.05, ny),
        xytext=(tx + 1.75, ty),
        arrowprops={
            "arrowstyle": "-|>",
            "color": "#b03030",
            "connectionstyle": "angle,angleA=-90,angleB=0,rad=0",
        },
    )
    ax.text(
        tx + 1.85,
        (ty + ny) / 2 + 1.2,
        "people's layers\n(predictions)",
        fontsize=8,
        color="#b03030",
        ha="left",
        va="center",
        rotation=90,
    )
    ax.set_title("One ZondaAgent.step: data flow", fontsize=12)
    fig.tight_layout()
    fig.savefig(OUT)
    plt.close(fig)
    return OUT


if __name__ == "__main__":
    print(f"wrote {main()}")

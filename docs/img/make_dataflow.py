"""Draw ``docs/img/dataflow.png``: the data flow of one agent step (DESIGN.md section 3).

Run ``python docs/img/make_dataflow.py`` (needs the ``viz`` extra: matplotlib) after changing
the picture; the PNG is committed so the site builds without matplotlib.
"""

from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).resolve().parent / "dataflow.png"

# (key, x, y, title, detail, colour): the pipeline in the middle, the models on the left
BOXES = [
    (
        "obs",
        5.0,
        11.0,
        "Observation",
        "rgb, depth, intrinsics,\ncam2world, base2world, t",
        "#dfe7f2",
    ),
    ("perc", 5.0, 9.4, "perception", "detect(target, stairs, person)\nembed image", "#fde9c9"),
    (
        "track",
        8.6,
        7.8,
        "tracking",
        "person masks -> 3D centroids\nKalman tracks + predictions",
        "#f6d2d2",
    ),
    (
        "map",
        5.0,
        7.8,
        "static mapping (FloorMap)",
        "object voxels, semantic heat,\ntraversable, observed",
        "#d8efd8",
    ),
    (
        "buf",
        1.4,
        7.8,
        "verification buffer",
        "views of target detections\nper object instance",
        "#e6dcf2",
    ),
    (
        "mode",
        5.0,
        6.0,
        "mode logic (agent)",
        "SPIN -> EXPLORE | APPROACH -> VERIFY -> STOP\nno frontier -> CROSS_FLOOR -> EXPLORE",
        "#eeeeee",
    ),
    (
        "plan",
        5.0,
        4.3,
        "goal and path",
        "cost = traversable AND NOT dynamic\nA* / Dijkstra",
        "#dfe7f2",
    ),
    ("ctrl", 5.0, 2.75, "controller", "discrete actions or\nMPPI velocity command", "#fde9c9"),
    ("act", 5.0, 1.2, "Action", "DiscreteAction | VelocityCommand", "#dfe7f2"),
]
MODELS = [
    ("det", 0.9, 10.4, "ObjectDetector\nImageTextEmbedder", "perc"),
    ("vlm", 0.9, 6.0, "TargetVerifier\nFloorReasoner\nRoomPrior", "mode"),
]
ARROWS = [
    ("obs", "perc"),
    ("perc", "map"),
    ("perc", "track"),
    ("perc", "buf"),
    ("track", "map"),
    ("map", "mode"),
    ("buf", "mode"),
    ("mode", "plan"),
    ("plan", "ctrl"),
    ("ctrl", "act"),
]


def main() -> Path:
    """Draw the picture and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    fig, ax = plt.subplots(figsize=(9.0, 9.6), dpi=110)
    ax.set_xlim(-0.9, 10.9)
    ax.set_ylim(0.4, 11.8)
    ax.axis("off")
    width, height = 3.3, 1.05
    centres = {}
    for key, x, y, title, detail, colour in BOXES:
        w = 5.4 if key == "mode" else width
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
        sx, sy, _ = centres[src]
        dx, dy, _ = centres[dst]
        start = (sx, sy - height / 2 - 0.05) if abs(sy - dy) > 0.1 else (sx, sy)
        end = (dx, dy + height / 2 + 0.05) if abs(sy - dy) > 0.1 else (dx, dy)
        if abs(sy - dy) <= 0.1:  # side by side: from edge to edge
            direction = 1.0 if dx > sx else -1.0
            start = (sx + direction * width / 2, sy)
            end = (dx - direction * width / 2, dy)
        ax.annotate("", xy=end, xytext=start, arrowprops={"arrowstyle": "-|>", "color": "#333333"})
    # the dynamic layer goes around the mode logic straight to the cost grid
    tx, ty, _ = centres["track"]
    px, py, _ = centres["plan"]
    ax.annotate(
        "",
        xy=(px + width / 2 + 0.05, py),
        xytext=(tx, ty - height / 2 - 0.05),
        arrowprops={
            "arrowstyle": "-|>",
            "color": "#b03030",
            "connectionstyle": "angle,angleA=-90,angleB=180,rad=0",
        },
    )
    ax.text(
        tx + 0.1,
        (ty + py) / 2 - 0.3,
        "dynamic layer\n(predicted people)",
        fontsize=8,
        color="#b03030",
        ha="left",
        va="center",
    )
    ax.set_title("One ZondaAgent.step: data flow", fontsize=12)
    fig.tight_layout()
    fig.savefig(OUT)
    plt.close(fig)
    return OUT


if __name__ == "__main__":
    print(f"wrote {main()}")

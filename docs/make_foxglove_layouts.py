"""Make the Foxglove layouts shipped in ``docs/``: open one in Foxglove (Layouts, Import from
file) and the robot's view is there, the ball and posts drawn over the camera image.

* ``foxglove_recording.json``: a recording of ``vision record`` (or the viewer's record button,
  or ``vision recording annotate``) of the NAO's lower camera: the image with the annotations,
  the painted index image, the ball's ground position plotted;
* ``foxglove_live.json``: ``vision serve --foxglove`` / ``vision run --foxglove`` (connect to
  ``ws://127.0.0.1:8765``): the same panels on the live channels, and the loop's state.

Written with foxglove-sdk's own layout classes (``foxglove.layouts``), so the files are what
Foxglove reads, not a hand-made guess. Run: python docs/make_foxglove_layouts.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from foxglove import layouts as fl

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from vision.detection_recording import BALL_TOPIC, annotations_topic, index_topic
from vision.serve import foxglove_live as live

OUT = Path(__file__).parent


def image(title: str, topic: str, annotations: tuple[str, ...] = ()) -> fl.ImagePanel:
    return fl.ImagePanel(
        title=title,
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=topic,
                annotations={t: fl.ImageAnnotationSettings(visible=True) for t in annotations},
            )
        ),
    )


def layout(camera: str, index: str, notes: str, ball: str, state: str | None) -> fl.Layout:
    plot = fl.PlotPanel(
        title="ball on the ground (m, from the robot's feet)",
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value=f"{ball}.point.x", label="x (ahead)"),
                fl.PlotSeries(value=f"{ball}.point.y", label="y (left)"),
            ]
        ),
    )
    side: list[fl.SplitItem] = [
        fl.SplitItem(proportion=1, content=image("index image", index)),
        fl.SplitItem(proportion=1, content=plot),
    ]
    if state is not None:
        side.append(
            fl.SplitItem(
                proportion=1,
                content=fl.RawMessagesPanel(
                    title="vision state", config=fl.RawMessagesConfig(topic_path=state)
                ),
            )
        )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=2, content=image("camera", camera, (notes,))),
                fl.SplitItem(
                    proportion=1, content=fl.SplitContainer(direction="column", items=side)
                ),
            ],
        )
    )


def main() -> None:
    made = {
        "foxglove_recording.json": layout(
            "/camera/lower/image",
            index_topic("lower"),
            annotations_topic("lower"),
            BALL_TOPIC,
            None,
        ),
        "foxglove_live.json": layout(
            live.IMAGE_TOPIC,
            live.INDEX_TOPIC,
            live.ANNOTATIONS_TOPIC,
            live.BALL_TOPIC,
            live.STATE_TOPIC,
        ),
    }
    for name, made_layout in made.items():
        text = json.dumps(json.loads(made_layout.to_json()), indent=1) + "\n"
        (OUT / name).write_text(text)
        print(f"wrote {OUT / name}")


if __name__ == "__main__":
    main()

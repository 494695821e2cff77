"""The page (gradio): what to write (a stroke drawn on a canvas, a stroke image, a character image
with its character, a line of text with an optional font), the method and the writer; back come the
target beside the written image, the IoU, the arm writing it and every file the write wrote.
The writing itself is ``calligraphy.app.request``, write.py's path."""

from __future__ import annotations

import html

import gradio as gr

from calligraphy.app.request import KEEP_S, Outcome, Requests
from calligraphy.app.settings import BUILT_IN
from calligraphy.config.values import make_device
from calligraphy.data import STROKE_TYPES
from calligraphy.nets.pretrained import shipped_writers
from calligraphy.nets.writers import DEFAULT_WRITER
from calligraphy.writing.stroke_methods import STROKE_METHODS

__all__ = ["build_page"]

ANY_CLASS = ""  # the stroke dropdown's "not said": stroke=null, as write.yaml leaves it
CANVAS_PX = 320  # the canvas side; a stroke is cropped to its ink before the writer reads it, so any size does
BRUSH_PX = 12  # the canvas brush's radius: a stroke about as wide, for its length, as the data set's
TITLE = "Calligraphy robot"
CSS = ".error { color: #b00020; font-family: monospace; white-space: pre-wrap; } .iou { font-weight: bold; }"


def stroke_choices() -> list[tuple[str, str]]:
    """The stroke dropdown: "not said" first, then every cnchar stroke type by letter and name."""
    return [("not said (the writer's only class)", ANY_CLASS)] + [
        (f"{letter}  {t.name}  {t.english}", letter) for letter, t in STROKE_TYPES.items()
    ]


def device_name(device: str) -> str:
    """The device write.yaml's ``device`` names (auto: cuda where torch sees a GPU); a ValueError for one torch lacks."""
    try:
        return str(make_device(device))
    except (ValueError, RuntimeError) as e:  # torch's words for a device type it does not know
        raise ValueError(f"device: {str(e).splitlines()[0]}") from None


def summary_html(outcome: Outcome) -> str:
    """One line per written stroke or character: its IoU (``.iou``, which the page's test reads), what wrote it, how long."""
    lines = []
    for r in outcome.results:
        if "character" in r:
            what = f"character {r['character']} ({r['strokes']} strokes)"
        else:
            what = f"stroke {r['class']}" if r["class"] else "a stroke of no given type"
        lines.append(
            f'<p>IoU <span class="iou">{r["iou"]:.4f}</span> &middot; {html.escape(what)} by {outcome.method}'
            f" &middot; {r['duration_s']:.2f} s of arm time, {r['samples']} rows of joints.csv</p>"
        )
    if outcome.warning:
        lines.append(f'<p class="error">{html.escape(outcome.warning)}</p>')
    return "".join(lines)


def shown(outcome: Outcome) -> tuple:
    """The outputs' values: the error line, the summary, the previews, the animations, the files."""
    if outcome.error is not None:
        return f'<p class="error">{html.escape(outcome.error)}</p>', "", [], [], []
    names = [r["character"] if "character" in r else (r["class"] or "stroke") for r in outcome.results]
    panels = ["reference | written" if "character" in r else "original | target | written" for r in outcome.results]
    previews = [(str(p), f"{n}: {what}") for p, n, what in zip(outcome.previews, names, panels)]
    animations = [(str(p), f"{n}: the arm writing it") for p, n in zip(outcome.animations, names)]
    return "", summary_html(outcome), previews, animations, [str(p) for p in outcome.files]


def build_page(requests: Requests, runs: list[str]) -> gr.Blocks:
    """The page over ``requests``; ``runs``: run folders offered as writers beside the built-in one."""
    base = requests.base
    # gradio's own copies (uploads, the files it serves) go as the request folders do: an hour on
    keep = (int(KEEP_S), int(KEEP_S))
    with gr.Blocks(title=TITLE, analytics_enabled=False, delete_cache=keep) as page:
        gr.Markdown(
            f"# {TITLE}\nThe simulated 4-DOF arm writes what you give it (write.py's settings: conf/write.yaml). "
            f"Writing on **{device_name(base.device)}**; a write is stopped after {requests.time_limit_s:g} s."
        )
        with gr.Row():
            with gr.Column(scale=1):
                method = gr.Radio(list(STROKE_METHODS), value=base.method, label="method", elem_id="method")
                writer = gr.Dropdown(
                    [BUILT_IN, *(n for n in shipped_writers() if n != DEFAULT_WRITER), *runs],
                    value=BUILT_IN,
                    allow_custom_value=True,
                    label=f"writer: built-in ({DEFAULT_WRITER}), another shipped one, or a run folder of train.py (type its path)",
                    elem_id="writer",
                )
                inputs = input_tabs(requests, method, writer)
                animations = opened_gallery("the arm writing it", "animations")
            with gr.Column(scale=1):
                error = gr.HTML(elem_id="error")
                summary = gr.HTML(elem_id="summary")
                previews = opened_gallery("target | written", "previews")
                files = gr.File(label="the files the write wrote", file_count="multiple", elem_id="files")
        for button, handler, fields in inputs:
            button.click(
                handler,
                inputs=[*fields, method, writer],
                outputs=[error, summary, previews, animations, files],
                concurrency_id="write",
            )
    return page


def opened_gallery(label: str, elem_id: str) -> gr.Gallery:
    """A gallery opened on its first image, shown whole (a wide preview, an animation), not as square thumbnails."""
    return gr.Gallery(label=label, preview=True, selected_index=0, object_fit="contain", height=420, elem_id=elem_id)


def input_tabs(requests: Requests, method, writer) -> list[tuple]:
    """The four ways in, one tab each: (its write button, its handler, its input fields)."""
    ask = lambda **values: shown(requests.write(**values))  # noqa: E731
    with gr.Tabs():
        with gr.Tab("Draw a stroke", id="draw"):
            canvas = gr.Sketchpad(
                type="filepath",
                image_mode="L",  # transparent paper comes as white: dark ink on light paper
                format="png",
                canvas_size=(CANVAS_PX, CANVAS_PX),
                fixed_canvas=True,
                brush=gr.Brush(colors=["#000000"], color_mode="fixed", default_size=BRUSH_PX),
                layers=False,
                label="draw one stroke (pick the brush on the left)",
                elem_id="canvas",
            )
            drawn_class = gr.Dropdown(stroke_choices(), value=ANY_CLASS, label="stroke type", elem_id="draw-stroke")
            draw = gr.Button("Write", variant="primary", elem_id="write-draw")
        with gr.Tab("Stroke image", id="stroke"):
            stroke_file = gr.File(label="a stroke image", type="filepath", elem_id="stroke-file")
            stroke_class = gr.Dropdown(stroke_choices(), value=ANY_CLASS, label="stroke type", elem_id="stroke-stroke")
            stroke = gr.Button("Write", variant="primary", elem_id="write-stroke")
        with gr.Tab("Character image", id="character"):
            char_file = gr.File(label="an image of one character", type="filepath", elem_id="character-file")
            char = gr.Textbox(label="the character it shows", max_length=8, elem_id="character")
            character = gr.Button("Write", variant="primary", elem_id="write-character")
        with gr.Tab("Text", id="text"):
            text = gr.Textbox(label="characters to write", elem_id="text")
            font = gr.File(label="a font (.ttf .otf .ttc .otc; none: the data's strokes)", type="filepath")
            face = gr.Number(requests.base.font_index, precision=0, label="face of a font collection", minimum=0)
            line = gr.Button("Write", variant="primary", elem_id="write-text")

    def from_canvas(drawn, letter, method, writer):
        composite = (drawn or {}).get("composite")
        if composite is None:
            return shown(Outcome(error="error: draw a stroke on the canvas first"))
        return ask(image=composite, stroke=letter or None, method=method, writer=writer)

    def from_stroke_file(path, letter, method, writer):
        if path is None:
            return shown(Outcome(error="error: choose a stroke image first"))
        return ask(image=path, stroke=letter or None, method=method, writer=writer)

    def from_character_file(path, character, method, writer):
        if path is None:
            return shown(Outcome(error="error: choose an image of the character first"))
        return ask(image=path, character=character, method=method, writer=writer)

    def from_text(characters, font_path, index, method, writer):
        return ask(text=characters, font=font_path, font_index=int(index or 0), method=method, writer=writer)

    return [
        (draw, from_canvas, [canvas, drawn_class]),
        (stroke, from_stroke_file, [stroke_file, stroke_class]),
        (character, from_character_file, [char_file, char]),
        (line, from_text, [text, font, face]),
    ]

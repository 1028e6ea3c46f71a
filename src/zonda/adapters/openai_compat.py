"""A VLM/LLM over the OpenAI-compatible chat-completions API (vLLM, Ollama, DashScope, ...).

:class:`OpenAICompatibleVLM` implements three protocols with one HTTP client:

* :class:`~zonda.protocols.TargetVerifier` -- ``verify(target, views)`` sends the views' images
  with the candidate's box and distance and asks for ``{"accepted", "confidence", "reason"}``;
* :class:`~zonda.protocols.FloorReasoner` -- ``classify(panorama)`` sends the panorama frames and
  asks for ``{"floor": "new_floor" | "landing" | "same_floor"}``;
* :class:`~zonda.protocols.RoomPrior` -- ``likely_room(target)`` asks, text only, for
  ``{"room": "..."}``.

Images travel as base64 PNG data URLs made by a small built-in encoder (:func:`encode_png`, no
Pillow). Replies are parsed leniently (:func:`parse_json_object`): a JSON object alone, inside a
code fence or surrounded by prose; keys and enum values in any case; booleans and numbers given
as strings. HTTP 429 and 5xx answers, time-outs and connection errors are retried with
exponential back-off; what still fails raises :class:`~zonda.errors.ModelCallError`, which the
agent turns into its configured fallback.

The HTTP client is `httpx <https://www.python-httpx.org>`_, imported when the class is built
(``pip install "zonda[vlm]"`` or ``pip install httpx``); the encoding and parsing functions need
only the standard library and NumPy.
"""

from __future__ import annotations

import base64
import json
import math
import re
import struct
import time
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from zonda._typing import ArrayLike
from zonda._validation import check_positive, describe
from zonda.errors import InvalidInputError, ModelCallError
from zonda.protocols import FloorClass
from zonda.types import Observation, Verdict, View

__all__ = [
    "FLOOR_CLASSES",
    "OpenAICompatibleVLM",
    "encode_png",
    "floor_messages",
    "parse_floor_class",
    "parse_json_object",
    "parse_room",
    "parse_verdict",
    "png_data_url",
    "room_messages",
    "subsample_image",
    "verify_messages",
]

FLOOR_CLASSES: tuple[FloorClass, ...] = ("new_floor", "landing", "same_floor")
"""The answers a :class:`~zonda.protocols.FloorReasoner` may give."""

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------------------------
# Images
# --------------------------------------------------------------------------------------------


def _check_image(rgb: ArrayLike, name: str) -> np.ndarray:
    img = np.asarray(rgb)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise InvalidInputError(
            f"{name} must be a uint8 array of shape (H, W, 3) or (H, W), got {describe(img)}"
        )
    if img.shape[0] == 0 or img.shape[1] == 0:
        raise InvalidInputError(f"{name} must have H, W >= 1, got shape {img.shape}")
    return img


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(kind + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def _paeth_residuals(rows: np.ndarray, bpp: int) -> np.ndarray:
    """PNG filter type 4 on every scanline at once: ``x - paeth(left, up, up_left)`` mod 256.

    The Paeth predictor reads the *unfiltered* neighbours, so the whole image filters in one
    vectorised pass (only decoding is sequential).
    """
    x = rows.astype(np.int16)
    a = np.zeros_like(x)
    a[:, bpp:] = x[:, :-bpp]  # left
    b = np.zeros_like(x)
    b[1:] = x[:-1]  # up
    c = np.zeros_like(x)
    c[1:, bpp:] = x[:-1, :-bpp]  # up-left
    p = a + b - c
    pa, pb, pc = np.abs(p - a), np.abs(p - b), np.abs(p - c)
    pred = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
    residual: np.ndarray = ((x - pred) & 0xFF).astype(np.uint8)
    return residual


def encode_png(rgb: ArrayLike, *, compress_level: int = 6, paeth: bool = True) -> bytes:
    """Encode an 8-bit image as a PNG file (zlib-compressed, Paeth-filtered by default).

    Parameters
    ----------
    rgb : array-like of shape (H, W, 3) or (H, W), uint8
        Colour (RGB) or grey image.
    compress_level : int, keyword-only
        zlib level 0-9.
    paeth : bool, keyword-only
        Filter every scanline with PNG's Paeth predictor (smaller files for camera images);
        ``False`` stores the rows unfiltered.

    Returns
    -------
    bytes
        A complete PNG file (signature, IHDR, one IDAT, IEND).

    Raises
    ------
    InvalidInputError
        When the image is not uint8 (H, W, 3) or (H, W), or the level is not in 0-9.

    Examples
    --------
    >>> png = encode_png(np.zeros((2, 3, 3), dtype=np.uint8))
    >>> png[:8] == b"\\x89PNG\\r\\n\\x1a\\n", png[16:24].hex()
    (True, '0000000300000002')
    """
    img = _check_image(rgb, "rgb")
    if isinstance(compress_level, bool) or compress_level not in range(10):
        raise InvalidInputError(f"compress_level must be an integer in 0-9, got {compress_level!r}")
    h, w = img.shape[:2]
    color_type, bpp = (2, 3) if img.ndim == 3 else (0, 1)
    rows = np.ascontiguousarray(img).reshape(h, -1)
    data, kind = (_paeth_residuals(rows, bpp), 4) if paeth else (rows, 0)
    # Each scanline starts with its filter type byte (0 = none, 4 = Paeth).
    raw = np.concatenate([np.full((h, 1), kind, dtype=np.uint8), data], axis=1).tobytes()
    header = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    return b"".join(
        (
            _PNG_SIGNATURE,
            _png_chunk(b"IHDR", header),
            _png_chunk(b"IDAT", zlib.compress(raw, compress_level)),
            _png_chunk(b"IEND", b""),
        )
    )


def subsample_image(rgb: ArrayLike, *, max_side: int | None) -> np.ndarray:
    """Shrink an image by an integer stride so that its longer side is at most ``max_side``.

    Parameters
    ----------
    rgb : array-like of shape (H, W, 3) or (H, W), uint8
    max_side : int or None, keyword-only
        Longest side in pixels after shrinking; ``None`` keeps the image as it is.

    Returns
    -------
    numpy.ndarray of shape (ceil(H / s), ceil(W / s), ...)
        ``rgb[::s, ::s]`` with the smallest stride ``s`` that fits.

    Raises
    ------
    InvalidInputError
        When the image is malformed or ``max_side < 1``.

    Examples
    --------
    >>> subsample_image(np.zeros((480, 640, 3), dtype=np.uint8), max_side=320).shape
    (240, 320, 3)
    """
    img = _check_image(rgb, "rgb")
    if max_side is None:
        return img
    if isinstance(max_side, bool) or not isinstance(max_side, int) or max_side < 1:
        raise InvalidInputError(f"max_side must be an integer >= 1 or None, got {max_side!r}")
    stride = math.ceil(max(img.shape[:2]) / max_side)
    return img if stride <= 1 else img[::stride, ::stride]


def png_data_url(rgb: ArrayLike, *, max_side: int | None = None) -> str:
    """A ``data:image/png;base64,...`` URL of an image (optionally shrunk first).

    Raises
    ------
    InvalidInputError
        As :func:`encode_png` and :func:`subsample_image`.

    Examples
    --------
    >>> png_data_url(np.zeros((1, 1, 3), dtype=np.uint8))[:30]
    'data:image/png;base64,iVBORw0K'
    """
    png = encode_png(subsample_image(rgb, max_side=max_side))
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


# --------------------------------------------------------------------------------------------
# Prompts
# --------------------------------------------------------------------------------------------

_SYSTEM = (
    "You are the perception module of an indoor mobile robot. Answer with one JSON object and "
    "nothing else: no code fence, no explanation outside the JSON."
)


def _image_part(rgb: np.ndarray, max_side: int | None) -> dict[str, Any]:
    return {"type": "image_url", "image_url": {"url": png_data_url(rgb, max_side=max_side)}}


def _check_target(target: Any) -> str:
    if not isinstance(target, str) or not target.strip():
        raise InvalidInputError(f"target must be a non-empty str, got {describe(target)}")
    return target.strip()


def verify_messages(
    target: str, views: Sequence[View], *, max_side: int | None = 512
) -> list[dict[str, Any]]:
    """Chat messages asking whether ``views`` show a ``target``.

    Each view with an image becomes one image part, preceded by a line giving its box in
    pixels and its distance, so the model knows which object is meant. Views without an image
    are skipped.

    Parameters
    ----------
    target : str
        The object category (e.g. ``"toilet"``).
    views : sequence of View
        The views to show, best first (e.g. the best near and the best far view).
    max_side : int or None, keyword-only
        Images are shrunk to this longest side before encoding.

    Returns
    -------
    list of dict
        ``[system, user]`` messages in the chat-completions format.

    Raises
    ------
    InvalidInputError
        When ``target`` is empty, ``views`` is empty or holds a non-View.
    ModelCallError
        When no view has an image (a VLM cannot answer; the caller's fallback decides).

    Examples
    --------
    >>> view = View(np.zeros((4, 4, 3), np.uint8), [0, 0, 2, 2], 0.25, 0.9, 1.2, np.eye(4),
    ...             0.0, 0.5)
    >>> [part["type"] for part in verify_messages("tv", [view])[1]["content"]]
    ['text', 'text', 'image_url', 'text']
    """
    name = _check_target(target)
    if isinstance(views, View) or not isinstance(views, Sequence) or len(views) == 0:
        raise InvalidInputError(
            f"views must be a non-empty sequence of View, got {describe(views)}"
        )
    parts: list[dict[str, Any]] = [
        {
            "type": "text",
            "text": (
                f"The robot is looking for a {name}. The images below show one candidate object "
                "from different viewpoints; the box gives its pixel position in each image."
            ),
        }
    ]
    shown = 0
    for i, view in enumerate(views):
        if not isinstance(view, View):
            raise InvalidInputError(f"views[{i}] must be a View, got {describe(view)}")
        if view.image is None:
            continue
        shown += 1
        x0, y0, x1, y1 = np.rint(view.box_xyxy).astype(int).tolist()
        parts.append(
            {
                "type": "text",
                "text": (
                    f"View {shown}: box [x_min, y_min, x_max, y_max] = [{x0}, {y0}, {x1}, {y1}] "
                    f"in a {view.image.shape[1]}x{view.image.shape[0]} image, "
                    f"about {view.distance_m:.1f} m away."
                ),
            }
        )
        parts.append(_image_part(view.image, max_side))
    if shown == 0:
        raise ModelCallError("none of the views has an image; a VLM cannot verify depth only")
    parts.append(
        {
            "type": "text",
            "text": (
                f"Is the boxed object a {name}? Look-alikes (a picture of one, a similar object) "
                'are not. Reply exactly as JSON: {"accepted": true or false, "confidence": a '
                'number from 0 to 1, "reason": "a few words"}'
            ),
        }
    )
    return [{"role": "system", "content": _SYSTEM}, {"role": "user", "content": parts}]


def floor_messages(
    panorama: Sequence[Observation], *, max_images: int = 12, max_side: int | None = 384
) -> list[dict[str, Any]]:
    """Chat messages asking whether a panorama shows a new floor, a stair landing or neither.

    Parameters
    ----------
    panorama : sequence of Observation
        The frames of a 360-degree turn (usually 12); frames without ``rgb`` are skipped.
    max_images : int, keyword-only
        At most this many frames are sent, evenly spaced over the panorama.
    max_side : int or None, keyword-only
        Images are shrunk to this longest side before encoding.

    Returns
    -------
    list of dict
        ``[system, user]`` messages.

    Raises
    ------
    InvalidInputError
        When ``panorama`` is empty or holds a non-Observation, or ``max_images < 1``.
    ModelCallError
        When no frame has an RGB image.

    Examples
    --------
    >>> from zonda.types import CameraIntrinsics
    >>> k = CameraIntrinsics.from_hfov(4, 3, 1.5)
    >>> obs = Observation(np.ones((3, 4)), k, np.eye(4), np.eye(4), 0.0,
    ...                   rgb=np.zeros((3, 4, 3), np.uint8))
    >>> parts = floor_messages([obs] * 12, max_images=4)[1]["content"]
    >>> sum(p["type"] == "image_url" for p in parts)
    4
    """
    if not isinstance(panorama, Sequence) or len(panorama) == 0:
        raise InvalidInputError(
            f"panorama must be a non-empty sequence of Observation, got {describe(panorama)}"
        )
    if isinstance(max_images, bool) or not isinstance(max_images, int) or max_images < 1:
        raise InvalidInputError(f"max_images must be an integer >= 1, got {max_images!r}")
    images = []
    for i, frame in enumerate(panorama):
        if not isinstance(frame, Observation):
            raise InvalidInputError(f"panorama[{i}] must be an Observation, got {describe(frame)}")
        if frame.rgb is not None:
            images.append(frame.rgb)
    if not images:
        raise ModelCallError("no panorama frame has an RGB image; a VLM cannot classify the floor")
    if len(images) > max_images:
        keep = np.linspace(0, len(images) - 1, max_images).round().astype(int)
        images = [images[i] for i in keep]
    parts: list[dict[str, Any]] = [
        {
            "type": "text",
            "text": (
                "The robot has just walked up or down a staircase and turned 360 degrees in "
                f"place. These {len(images)} images were taken during the turn."
            ),
        }
    ]
    parts += [_image_part(img, max_side) for img in images]
    parts.append(
        {
            "type": "text",
            "text": (
                "Where does the robot stand? 'new_floor': on a floor of the building with rooms "
                "or corridors to explore; 'landing': on an intermediate stair landing between "
                "flights; 'same_floor': it did not leave the floor it was on. Reply exactly as "
                'JSON: {"floor": "new_floor" or "landing" or "same_floor", "reason": "a few words"}'
            ),
        }
    )
    return [{"role": "system", "content": _SYSTEM}, {"role": "user", "content": parts}]


def room_messages(target: str) -> list[dict[str, Any]]:
    """Chat messages asking which room type most likely holds ``target`` (text only).

    Raises
    ------
    InvalidInputError
        When ``target`` is not a non-empty string.

    Examples
    --------
    >>> room_messages("bed")[1]["content"][:42]
    'In a typical home or office building, whic'
    """
    name = _check_target(target)
    return [
        {"role": "system", "content": _SYSTEM},
        {
            "role": "user",
            "content": (
                f"In a typical home or office building, which type of room most likely contains "
                f'a {name}? Reply exactly as JSON: {{"room": "the room type, e.g. kitchen"}}'
            ),
        },
    ]


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------

_FENCE = re.compile(r"```[a-zA-Z0-9_-]*\s*(.*?)```", re.DOTALL)


def _lower_keys(obj: dict[str, Any]) -> dict[str, Any]:
    return {str(k).strip().lower(): v for k, v in obj.items()}


def parse_json_object(text: str) -> dict[str, Any]:
    """The first JSON object in a model reply, with lower-cased keys.

    Accepts a bare object, one inside a Markdown code fence (with or without a language tag)
    and one surrounded by prose. Single quotes, trailing commas and other non-JSON are not
    repaired.

    Parameters
    ----------
    text : str
        The reply's content.

    Returns
    -------
    dict
        The object; keys stripped and lower-cased (values untouched).

    Raises
    ------
    ModelCallError
        When the reply holds no JSON object.

    Examples
    --------
    >>> parse_json_object('Sure! ```json\\n{"Accepted": "Yes"}\\n``` Hope that helps.')
    {'accepted': 'Yes'}
    """
    if not isinstance(text, str):
        raise ModelCallError(f"the model reply must be text, got {describe(text)}")
    candidates = [text.strip(), *(m.strip() for m in _FENCE.findall(text))]
    for candidate in candidates:
        try:
            obj = json.loads(candidate)
        except ValueError:
            continue
        if isinstance(obj, dict):
            return _lower_keys(obj)
    decoder = json.JSONDecoder()
    for match in re.finditer(r"\{", text):
        try:
            obj, _ = decoder.raw_decode(text, match.start())
        except ValueError:
            continue
        if isinstance(obj, dict):
            return _lower_keys(obj)
    raise ModelCallError(f"the model reply holds no JSON object: {describe(text)}")


_TRUE = {"true", "yes", "y", "1", "accept", "accepted", "correct", "match"}
_FALSE = {"false", "no", "n", "0", "reject", "rejected", "incorrect", "none"}


def _as_bool(value: Any, key: str) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float) and value in (0, 1):
        return bool(value)
    if isinstance(value, str):
        word = value.strip().strip(".!").lower()
        if word in _TRUE:
            return True
        if word in _FALSE:
            return False
    raise ModelCallError(f"the model's {key!r} must be a yes/no answer, got {describe(value)}")


def _as_fraction(value: Any, key: str) -> float:
    percent = False
    raw = value
    if isinstance(value, str):
        text = value.strip()
        percent = text.endswith("%")
        try:
            raw = float(text.rstrip("%").strip())
        except ValueError:
            raise ModelCallError(
                f"the model's {key!r} must be a number, got {describe(value)}"
            ) from None
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
        raise ModelCallError(f"the model's {key!r} must be a finite number, got {describe(value)}")
    number = float(raw)
    if percent or 1.0 < number <= 100.0:
        number /= 100.0
    if not 0.0 <= number <= 1.0:
        raise ModelCallError(
            f"the model's {key!r} must be in [0, 1] (or a percentage), got {describe(value)}"
        )
    return number


def _first_key(obj: Mapping[str, Any], keys: Sequence[str]) -> Any:
    for key in keys:
        if key in obj:
            return obj[key]
    return None


def parse_verdict(text: str) -> Verdict:
    """A :class:`~zonda.types.Verdict` from a verifier reply.

    The decision is read from ``accepted`` (or ``accept``, ``answer``, ``match``, ``is_target``,
    ``decision``) as a boolean, ``"yes"``/``"no"``, ``"true"``/``"false"`` or 0/1 in any case. The
    confidence from ``confidence`` (or ``score``, ``probability``) as a number or numeric
    string; values in (1, 100] and strings ending in ``%`` are percentages. A missing
    confidence means the model stated its decision without doubt: 1.0. A reply with no JSON
    that starts with "yes" or "no" is read as that decision.

    Raises
    ------
    ModelCallError
        When the reply has no decision, or a value of the wrong kind.

    Examples
    --------
    >>> parse_verdict('{"ACCEPTED": "true", "confidence": "0.8", "reason": "seat and lid"}')
    Verdict(accepted=True, confidence=0.8, reason='seat and lid')
    """
    try:
        obj = parse_json_object(text)
    except ModelCallError:
        word = text.strip().lower() if isinstance(text, str) else ""
        if re.match(r"^(yes|no)\b", word):
            return Verdict(word.startswith("yes"), 1.0, text.strip())
        raise
    decision = _first_key(obj, ("accepted", "accept", "answer", "match", "is_target", "decision"))
    if decision is None:
        raise ModelCallError(f"the model reply has no 'accepted' field: {describe(obj)}")
    accepted = _as_bool(decision, "accepted")
    conf_value = _first_key(obj, ("confidence", "score", "probability"))
    confidence = 1.0 if conf_value is None else _as_fraction(conf_value, "confidence")
    reason = _first_key(obj, ("reason", "explanation", "rationale"))
    return Verdict(accepted, confidence, "" if reason is None else str(reason))


def _normalise_word(value: str) -> str:
    return re.sub(r"[\s\-]+", "_", value.strip().strip(".!'\"").lower())


def parse_floor_class(text: str) -> FloorClass:
    """A floor class from a floor-reasoner reply.

    Reads ``floor`` (or ``class``, ``answer``, ``label``, ``result``); case, spaces and hyphens
    do not matter (``"New Floor"`` is ``"new_floor"``); ``"stair landing"`` is ``"landing"``. A
    reply with no JSON is accepted when it names exactly one of the three classes.

    Raises
    ------
    ModelCallError
        When no valid class can be read; the message lists the valid ones.

    Examples
    --------
    >>> parse_floor_class('The robot is on a landing. {"Floor": "Stair Landing"}')
    'landing'
    """
    try:
        obj = parse_json_object(text)
    except ModelCallError:
        found = (
            {c for c in FLOOR_CLASSES if c in _normalise_word(text)}
            if isinstance(text, str)
            else set()
        )
        if len(found) == 1:
            return found.pop()
        raise
    value = _first_key(obj, ("floor", "class", "answer", "label", "result"))
    if isinstance(value, str):
        word = _normalise_word(value)
        for cls in FLOOR_CLASSES:
            if word == cls:
                return cls
        if word.endswith("landing"):
            return "landing"
    raise ModelCallError(
        f"the model's floor class must be one of {', '.join(FLOOR_CLASSES)}; got {describe(value)}"
    )


def parse_room(text: str) -> str:
    """A room type from a room-prior reply: ``room`` (or ``room_type``, ``answer``), lower case.

    Raises
    ------
    ModelCallError
        When the reply has no non-empty room string.

    Examples
    --------
    >>> parse_room('```\\n{"Room": " Bedroom "}\\n```')
    'bedroom'
    """
    obj = parse_json_object(text)
    value = _first_key(obj, ("room", "room_type", "answer"))
    if not isinstance(value, str) or not value.strip():
        raise ModelCallError(f"the model reply has no room name: {describe(obj)}")
    return " ".join(value.strip().lower().split())


# --------------------------------------------------------------------------------------------
# Client
# --------------------------------------------------------------------------------------------


def _reply_text(payload: Any) -> str:
    try:
        content = payload["choices"][0]["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise ModelCallError(
            f"the server's answer is not a chat completion: {describe(payload)}"
        ) from None
    if isinstance(content, list):  # content parts, as some servers return
        content = "".join(str(p.get("text", "")) for p in content if isinstance(p, dict))
    if not isinstance(content, str):
        raise ModelCallError(f"the completion's content is not text: {describe(content)}")
    return content


class OpenAICompatibleVLM:
    """A VLM served over an OpenAI-compatible chat-completions endpoint.

    Implements :class:`~zonda.protocols.TargetVerifier`, :class:`~zonda.protocols.FloorReasoner`
    and :class:`~zonda.protocols.RoomPrior`. Each call posts to ``{base_url}/chat/completions``
    with temperature 0 and parses the reply with :func:`parse_verdict`,
    :func:`parse_floor_class` or :func:`parse_room`.

    Parameters
    ----------
    base_url : str
        The API root including the version, e.g. ``"http://localhost:8000/v1"`` (vLLM),
        ``"http://localhost:11434/v1"`` (Ollama) or
        ``"https://dashscope-intl.aliyuncs.com/compatible-mode/v1"`` (DashScope).
    model : str
        The served model's name, e.g. ``"qwen3-vl-flash"``.
    api_key : str, optional, keyword-only
        Sent as ``Authorization: Bearer <api_key>``.
    timeout_s : float, keyword-only
        Time-out of one HTTP attempt (connect, read, write), seconds.
    max_retries : int, keyword-only
        Retries after the first attempt on HTTP 429, HTTP 5xx, time-outs and connection errors.
    backoff_s : float, keyword-only
        Wait before the first retry; it doubles with each retry up to ``max_backoff_s``. A
        ``Retry-After`` header in seconds takes precedence (also capped).
    max_backoff_s : float, keyword-only
        Longest wait between attempts, seconds.
    total_timeout_s : float, optional, keyword-only
        Budget of one call over all attempts and waits: an attempt gets at most the time left,
        and no retry starts once it is spent. Match it to the agent's ``verify.time_budget_s``
        (the agent treats an answer that came too late as a failure).
    max_tokens : int, keyword-only
        Completion length limit sent with each request.
    max_image_side : int or None, keyword-only
        Images are shrunk by an integer stride to at most this longest side.
    max_panorama_images : int, keyword-only
        At most this many panorama frames are sent to :meth:`classify`.
    json_mode : bool, keyword-only
        Also send ``response_format={"type": "json_object"}`` (for servers that support it).
    extra_headers : mapping of str to str, optional, keyword-only
        More HTTP headers for every request.

    Raises
    ------
    InvalidInputError
        When an argument is malformed.
    ImportError
        When httpx is not installed.

    Examples
    --------
    >>> import pytest; _ = pytest.importorskip("httpx")  # the example needs httpx
    >>> vlm = OpenAICompatibleVLM("http://127.0.0.1:8000/v1", "qwen3-vl-flash", timeout_s=5.0)
    >>> vlm.endpoint
    'http://127.0.0.1:8000/v1/chat/completions'
    >>> vlm.close()
    """

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        api_key: str | None = None,
        timeout_s: float = 20.0,
        max_retries: int = 2,
        backoff_s: float = 0.5,
        max_backoff_s: float = 8.0,
        total_timeout_s: float | None = None,
        max_tokens: int = 256,
        max_image_side: int | None = 512,
        max_panorama_images: int = 12,
        json_mode: bool = False,
        extra_headers: Mapping[str, str] | None = None,
    ) -> None:
        if not isinstance(base_url, str) or not re.match(r"^https?://\S+$", base_url):
            raise InvalidInputError(
                f"base_url must be an http(s) URL such as 'http://localhost:8000/v1', "
                f"got {describe(base_url)}"
            )
        if not isinstance(model, str) or not model.strip():
            raise InvalidInputError(f"model must be a non-empty str, got {describe(model)}")
        if api_key is not None and not isinstance(api_key, str):
            raise InvalidInputError(f"api_key must be a str or None, got {type(api_key).__name__}")
        for name, value in (("max_retries", max_retries), ("max_tokens", max_tokens)):
            low = 0 if name == "max_retries" else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidInputError(f"{name} must be an integer >= {low}, got {value!r}")
        if (
            isinstance(max_panorama_images, bool)
            or not isinstance(max_panorama_images, int)
            or max_panorama_images < 1
        ):
            raise InvalidInputError(
                f"max_panorama_images must be an integer >= 1, got {max_panorama_images!r}"
            )
        if max_image_side is not None and (
            isinstance(max_image_side, bool)
            or not isinstance(max_image_side, int)
            or max_image_side < 1
        ):
            raise InvalidInputError(
                f"max_image_side must be an integer >= 1 or None, got {max_image_side!r}"
            )
        self.timeout_s = check_positive(timeout_s, "timeout_s")
        self.backoff_s = check_positive(backoff_s, "backoff_s", allow_zero=True)
        self.max_backoff_s = check_positive(max_backoff_s, "max_backoff_s", allow_zero=True)
        self.total_timeout_s = (
            None if total_timeout_s is None else check_positive(total_timeout_s, "total_timeout_s")
        )
        self.base_url = base_url.rstrip("/")
        self.endpoint = self.base_url + "/chat/completions"
        self.model = model.strip()
        self.max_retries = max_retries
        self.max_tokens = max_tokens
        self.max_image_side = max_image_side
        self.max_panorama_images = max_panorama_images
        self.json_mode = bool(json_mode)
        headers = {"Content-Type": "application/json"}
        if api_key:
            headers["Authorization"] = f"Bearer {api_key}"
        headers.update(dict(extra_headers or {}))
        try:
            import httpx
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "OpenAICompatibleVLM needs httpx: pip install httpx (or zonda[vlm])"
            ) from exc
        self._httpx: Any = httpx
        self._client: Any = httpx.Client(headers=headers, timeout=httpx.Timeout(self.timeout_s))

    # -- protocol methods ----------------------------------------------------------------------

    def verify(self, target: str, views: Sequence[View]) -> Verdict:
        """Ask the VLM whether ``views`` show a ``target`` (see :func:`verify_messages`).

        Raises
        ------
        InvalidInputError
            When ``target`` or ``views`` is malformed.
        ModelCallError
            When no view has an image, the call fails after its retries, or the reply cannot
            be parsed.
        """
        messages = verify_messages(target, views, max_side=self.max_image_side)
        return parse_verdict(self.complete(messages))

    def classify(self, panorama: Sequence[Observation]) -> FloorClass:
        """Ask the VLM where the robot stands after a stair traversal (see :func:`floor_messages`).

        Raises
        ------
        InvalidInputError
            When ``panorama`` is malformed.
        ModelCallError
            When no frame has RGB, the call fails after its retries, or the reply is unusable.
        """
        messages = floor_messages(
            panorama, max_images=self.max_panorama_images, max_side=self.max_image_side
        )
        return parse_floor_class(self.complete(messages))

    def likely_room(self, target: str) -> str:
        """Ask the model which room type most likely holds ``target``.

        Raises
        ------
        InvalidInputError
            When ``target`` is not a non-empty string.
        ModelCallError
            When the call fails after its retries or the reply has no room name.
        """
        return parse_room(self.complete(room_messages(target)))

    # -- transport -----------------------------------------------------------------------------

    def complete(self, messages: list[dict[str, Any]]) -> str:
        """Post one chat completion and return the reply's text, retrying transient failures.

        Parameters
        ----------
        messages : list of dict
            Chat messages (``role`` and ``content``).

        Returns
        -------
        str
            ``choices[0].message.content`` of the answer.

        Raises
        ------
        ModelCallError
            On a non-retryable HTTP status (4xx other than 429), when every attempt failed
            (429, 5xx, time-out, connection error), or when the answer is not a completion.
        """
        body: dict[str, Any] = {
            "model": self.model,
            "messages": messages,
            "temperature": 0.0,
            "max_tokens": self.max_tokens,
        }
        if self.json_mode:
            body["response_format"] = {"type": "json_object"}
        httpx = self._httpx
        failure = "no attempt made"
        started = time.monotonic()
        attempts = 0
        for attempt in range(self.max_retries + 1):
            timeout_s = self.timeout_s
            if self.total_timeout_s is not None:
                left = self.total_timeout_s - (time.monotonic() - started)
                if left <= 0.0:
                    failure += f"; the call's budget of {self.total_timeout_s} s is spent"
                    break
                timeout_s = min(timeout_s, left)
            attempts += 1
            retry_after: float | None = None
            try:
                response = self._client.post(
                    self.endpoint, json=body, timeout=httpx.Timeout(timeout_s)
                )
            except httpx.TimeoutException as exc:
                failure = f"timed out after {timeout_s:.3g} s ({type(exc).__name__})"
            except httpx.TransportError as exc:
                failure = f"connection failed ({type(exc).__name__}: {exc})"
            else:
                status = response.status_code
                if status == 200:
                    try:
                        payload = response.json()
                    except ValueError:
                        raise ModelCallError(
                            f"the server at {self.endpoint} answered with non-JSON: "
                            f"{describe(response.text)}"
                        ) from None
                    return _reply_text(payload)
                if status != 429 and status < 500:
                    raise ModelCallError(
                        f"the server at {self.endpoint} refused the request: HTTP {status} "
                        f"{describe(response.text)}"
                    )
                failure = f"HTTP {status} {describe(response.text)}"
                retry_after = _retry_after_s(response.headers.get("retry-after"))
            if attempt < self.max_retries:
                wait = self.backoff_s * 2.0**attempt if retry_after is None else retry_after
                wait = min(wait, self.max_backoff_s)
                if self.total_timeout_s is not None:
                    wait = min(wait, max(0.0, self.total_timeout_s - (time.monotonic() - started)))
                time.sleep(wait)
        raise ModelCallError(
            f"the model call to {self.endpoint} failed after {attempts} attempt(s): {failure}"
        )

    def close(self) -> None:
        """Close the HTTP connection pool."""
        self._client.close()

    def __enter__(self) -> OpenAICompatibleVLM:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"OpenAICompatibleVLM({self.base_url!r}, {self.model!r})"


def _retry_after_s(value: str | None) -> float | None:
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        return None  # an HTTP date: use the exponential back-off instead
    return seconds if math.isfinite(seconds) and seconds >= 0.0 else None

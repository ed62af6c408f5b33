"""Type stub of the compiled extension module (see ``innermouth`` for the API)."""

from typing import Any, Callable, Optional

__version__: str

class Error(Exception): ...
class InputError(Error): ...
class NoFaceError(Error): ...
class MissingToolError(Error): ...

def apply(
    video: str,
    teeth: Optional[str],
    out: str,
    timing: Optional[str] = ...,
    lips: Optional[str] = ...,
    tongue: Optional[str] = ...,
    preset: str = ...,
    side_by_side: bool = ...,
    progress: Optional[Callable[[int, Optional[int]], Any]] = ...,
    transcript: Optional[str] = ...,
    exclude_person: Optional[str] = ...,
    reference_frame: Optional[int] = ...,
    model: Optional[str] = ...,
) -> dict[str, Any]: ...

class Filter:
    def __init__(
        self,
        teeth: Optional[str],
        lips: Optional[str],
        fps: float,
        timing: Optional[str] = ...,
        tongue: Optional[str] = ...,
        preset: str = ...,
        frames: Optional[int] = ...,
        exclude_person: Optional[str] = ...,
        model: Optional[str] = ...,
        timing_format: str = ...,
    ) -> None: ...
    def anchor_on(
        self,
        frames: list[bytes],
        height: int,
        width: int,
        reference_frame: Optional[int] = ...,
        source: str = ...,
    ) -> Optional[str]: ...
    def process(
        self, frame: bytes, height: int, width: int
    ) -> tuple[bytearray, bool, bool, Optional[str]]: ...
    @property
    def notes(self) -> list[str]: ...
    @property
    def frames(self) -> int: ...

def landmarks(image: bytes, height: int, width: int, model: Optional[str] = ...) -> list[dict[str, Any]]: ...
def landmarks_of_file(path: str, model: Optional[str] = ...) -> list[dict[str, Any]]: ...
def build_lip_db(
    videos: list[str],
    out: str,
    persons: Optional[list[str]] = ...,
    model: Optional[str] = ...,
    progress: Optional[Callable[[int, Optional[int]], Any]] = ...,
) -> dict[str, Any]: ...
def main(argv: list[str]) -> int: ...
def presets() -> list[str]: ...

"""The exceptions isotrace raises. They are defined here, in Python, and the compiled core raises
them (it imports this module), so that they have ordinary constructors, attributes and pickling.

Every one is an `isotrace.Error`, which is a `ValueError`: code written before these classes
existed, catching `ValueError`, still catches them.
"""

from typing import Optional

__all__ = ["Error", "SceneError", "MeshReadError", "PolygonizeError", "GpuError"]


class Error(ValueError):
    """The base of every error isotrace raises for bad input: catch it to catch them all."""


class SceneError(Error):
    """A scene file (or scene text) that cannot be read, parsed or validated.

    `file` is the file's name as given (``"<string>"`` for `parse_scene` without one,
    ``"builtin:NAME"`` for a built-in scene); `line` and `column` are 1-based, or None when the
    error has no position in the text (a file that cannot be read, a scene wrong as a whole).
    `message` is what is wrong, without the position; ``str(error)`` is ``file:line:column: message``.
    """

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    message: str

    def __init__(
        self, message: str, file: Optional[str] = None, line: Optional[int] = None, column: Optional[int] = None
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.column = column
        if file is None:
            text = message
        elif line is None:
            text = f"{file}: {message}"
        else:
            text = f"{file}:{line}:{column}: {message}"
        super().__init__(text)

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (type(self), (self.message, self.file, self.line, self.column))


class MeshReadError(Error):
    """A mesh file that cannot be read: missing, of an unknown format, malformed or invalid (a face
    referring to a vertex that does not exist). `path` is the file as given."""

    path: Optional[str]

    def __init__(self, message: str, path: Optional[str] = None) -> None:
        self.path = path
        super().__init__(message)

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (type(self), (str(self), self.path))


class PolygonizeError(Error):
    """A polygonization that cannot run as asked: a grid or volume too large for the memory limit,
    dimensions that do not fit the data, NaN in a volume, a level outside the data's range."""


class GpuError(Error):
    """A call with ``device="gpu"`` that the GPU cannot run: no adapter at all (the message names the
    fix: a GPU driver, or a software Vulkan driver such as Debian's and Ubuntu's
    ``mesa-vulkan-drivers``), an adapter that would not open a device, a device lost or out of
    memory, a scene or a batch of rays beyond the adapter's limits, a scene the GPU cannot encode.
    ``isotrace.devices()`` lists the adapters found; ``device="auto"`` runs on the CPU where none
    opens."""

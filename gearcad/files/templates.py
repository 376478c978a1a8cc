"""Reading templates: a TOML file becomes a validated :class:`~gearcad.core.design.Design`.

Everything that concerns the file itself (does it exist, is it a regular file, its size, its
encoding) is checked here, before the TOML is parsed, so that any bad file ends in one line
naming it. The validation of the keys is the core's (:func:`gearcad.core.design.design_from_dict`).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from gearcad.core.design import Design, design_from_dict
from gearcad.core.errors import DesignError, one_line

#: the largest template file gearcad reads, bytes
MAX_TEMPLATE_BYTES = 1_000_000


def read_toml(path: str | Path, what: str = "template") -> dict:
    """Parse a TOML file. A missing, unreadable, empty, oversized, binary or non-UTF-8 file, a
    folder, or bad TOML is a one-line DesignError naming the file."""
    p = Path(path)
    label = f"{what} {str(p)!r}"
    try:
        if p.is_dir():
            raise DesignError(f"{label}: is a folder, not a file")
        if not p.exists():
            raise DesignError(f"{label}: no such file")
        if not p.is_file():
            raise DesignError(f"{label}: not a regular file")
        size = p.stat().st_size
        if size > MAX_TEMPLATE_BYTES:
            raise DesignError(f"{label}: {size} bytes, larger than the limit of "
                              f"{MAX_TEMPLATE_BYTES} bytes for a template")
        with open(p, "rb") as fh:
            data = fh.read(MAX_TEMPLATE_BYTES + 1)
    except OSError as exc:
        raise DesignError(f"{label}: cannot be read ({exc.strerror or type(exc).__name__})"
                          ) from None
    if len(data) > MAX_TEMPLATE_BYTES:
        raise DesignError(f"{label}: larger than the limit of {MAX_TEMPLATE_BYTES} bytes")
    if not data.strip():
        raise DesignError(f"{label}: the file is empty")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff") or data[:4] in (b"\xff\xfe\x00\x00",
                                                            b"\x00\x00\xfe\xff"):
        raise DesignError(f"{label}: UTF-16/UTF-32 text; save the template as UTF-8")
    if b"\x00" in data:
        raise DesignError(f"{label}: a binary file (NUL bytes), not a TOML template")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise DesignError(f"{label}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line "
                          f"{line}); save the template as UTF-8") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{label}: not valid TOML ({one_line(exc)})") from None
    except (ValueError, RecursionError) as exc:   # digits beyond int's limit, deep nesting
        raise DesignError(f"{label}: not a usable TOML template ({one_line(exc)})") from None



def load_design(path: str | Path, derive_offsets: bool | None = None,
                exact_spline: bool | None = None) -> Design:
    """Read and validate a TOML template. Raises DesignError with a one-line message.
    ``derive_offsets`` and ``exact_spline``, where given, stand for ``tooth.derive_offsets``
    and ``circular_spline.exact_spline`` (the command-line flags of the same names)."""
    raw = read_toml(path)
    if exact_spline is not None:
        cs = raw.get("circular_spline")
        raw["circular_spline"] = {**(cs if isinstance(cs, dict) else {}),
                                  "exact_spline": bool(exact_spline)}
    return design_from_dict(raw, source=str(path), derive_offsets=derive_offsets)

"""Deterministic zip archives: the same entries give the same bytes.

An FMU and an SSP are zip files. ``zipfile`` stamps every entry with the current time
and the host's attributes, so two builds of the same sources would differ. Here every
entry is written in sorted order, dated 1980-01-01 (the zip format's epoch), with
mode 0644 and Unix as the creating system, deflated at a fixed level.
"""

import io
import zipfile
from pathlib import Path

#: the date every entry carries (the earliest a zip can hold)
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def zip_bytes(entries, level=9):
    """The archive of ``entries`` (name -> bytes or str, or an iterable of (name, data)
    pairs) as bytes. ``level`` is the deflate level (None: zlib's default, 6)."""
    items = sorted(entries.items() if isinstance(entries, dict) else entries)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=level) as zf:
        for name, data in items:
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            zf.writestr(info, data)
    return buf.getvalue()


def write_zip(path, entries, level=9):
    """Write ``zip_bytes(entries, level)`` to ``path``; returns the path."""
    path = Path(path)
    path.write_bytes(zip_bytes(entries, level))
    return path

"""A page in a real browser: headless Chromium (Debian's ``chromium`` package) renders a page
to a PNG and reports the page's JavaScript errors. Used for the interactive pages' screenshot
and their test; without Chromium on the machine it says so (None), never fails."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["chromium", "render_page", "screenshot"]

_NAMES = ("chromium", "chromium-browser", "google-chrome")


def chromium() -> str | None:
    """The path of a Chromium on this machine, or None."""
    return next((p for p in map(shutil.which, _NAMES) if p), None)


def render_page(page: Path, png: Path, size=(1400, 1200), timeout_s: float = 120.0) -> tuple[bool, list[str]]:
    """Render the page headless into png: (rendered, the console's error lines). Raises
    FileNotFoundError when there is no Chromium."""
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("no chromium on this machine (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        cmd = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", f"--user-data-dir={profile}",
               "--enable-logging=stderr", "--v=0", "--virtual-time-budget=15000", f"--window-size={size[0]},{size[1]}",
               f"--screenshot={png}", Path(page).resolve().as_uri()]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    errors = [line for line in r.stderr.splitlines() if "CONSOLE" in line and ("Error" in line or "Uncaught" in line)]
    return Path(png).exists() and Path(png).stat().st_size > 0, errors


def screenshot(page: Path, png: Path):
    """png of the page, or None without Chromium (or when it cannot render)."""
    try:
        ok, _ = render_page(page, png)
    except (FileNotFoundError, subprocess.SubprocessError, OSError):
        return None
    return png if ok else None

"""Look at a report the way a reader does: headless Chromium (Debian package ``chromium``).

:func:`screenshot` renders a page to PNG; :func:`image_states` loads it and reports, for every
``<img>``, whether it decoded (natural size > 0) and where it sits on the page, so a test can
check that no figure is a broken-image box and that each figure's region of the screenshot is
not blank.  Used by the tests and to make the README's screenshot; the product itself never
needs a browser.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: Names the Chromium binary goes by (Debian: ``chromium``).
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")

_PROBE = """<script>
window.addEventListener('load', function () {
  var out = [];
  for (var i = 0; i < document.images.length; i++) {
    var im = document.images[i], r = im.getBoundingClientRect();
    out.push({ok: im.complete && im.naturalWidth > 0, w: im.naturalWidth, h: im.naturalHeight,
              x: r.left + window.scrollX, y: r.top + window.scrollY, cw: r.width, ch: r.height});
  }
  var pre = document.createElement('pre');
  pre.id = 'image-probe';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def chromium() -> str | None:
    """Path of the Chromium binary, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess[str]:
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium is not installed (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        argv = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                "--no-first-run", "--disable-extensions", f"--user-data-dir={profile}", *args]
        return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, check=False)


def screenshot(page: str | Path, png: str | Path, width: int = 1200, height: int = 2400,
               timeout: float = 120.0) -> Path:
    """Render ``page`` (an HTML file) to ``png`` at ``width`` x ``height`` CSS pixels."""
    png = Path(png).resolve()
    proc = _run([f"--window-size={width},{height}", f"--screenshot={png}",
                 "--virtual-time-budget=5000", Path(page).resolve().as_uri()], timeout)
    if not png.exists():
        raise RuntimeError(f"chromium wrote no screenshot (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-500:]}")
    return png


def image_states(page: str | Path, width: int = 1200, timeout: float = 120.0) -> list[dict]:
    """For each image of ``page``: ``ok`` (decoded), natural ``w``/``h``, and its box on the
    page (``x``, ``y``, ``cw``, ``ch``, CSS pixels) at window width ``width``."""
    text = Path(page).read_text(encoding="utf-8")
    with tempfile.TemporaryDirectory(prefix="report-probe-") as tmp:
        probe = Path(tmp) / "probe.html"
        probe.write_text(text.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
        # images with relative paths resolve against the report's own folder
        for sibling in Path(page).parent.iterdir():
            if sibling.is_dir():
                (Path(tmp) / sibling.name).symlink_to(sibling.resolve())
        proc = _run([f"--window-size={width},2000", "--virtual-time-budget=5000", "--dump-dom",
                     probe.as_uri()], timeout)
    found = re.search(r'<pre id="image-probe">(.*?)</pre>', proc.stdout, re.S)
    if found is None:
        raise RuntimeError(f"the page did not load in chromium (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-500:]}")
    import html as _html
    return json.loads(_html.unescape(found.group(1)))

"""mjland's MJCF models, found from the package location (never the working directory)."""

from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent


def scene_path(domain: str) -> Path:
    """Returns the path of a domain's scene XML, e.g. scene_path("ship_landing")."""
    path = MODELS_DIR / "scenes" / f"{domain}.xml"
    if not path.is_file():
        known = sorted(p.stem for p in (MODELS_DIR / "scenes").glob("*.xml"))
        raise FileNotFoundError(f"no scene for domain {domain!r}; known: {', '.join(known)}")
    return path

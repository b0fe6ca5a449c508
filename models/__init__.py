"""MJCF models shipped with the package: ``quarter_car.xml``."""

from importlib import resources
from pathlib import Path


def model_path(name: str) -> Path:
    """Filesystem path of a shipped MJCF model, e.g. ``model_path("quarter_car.xml")``.

    Raises
    ------
    FileNotFoundError
        If no such model is shipped; the message lists the shipped ones.
    """
    folder = resources.files(__name__)
    path = Path(str(folder / name))
    if not path.is_file():
        shipped = sorted(p.name for p in folder.iterdir() if p.name.endswith(".xml"))
        raise FileNotFoundError(f"no model '{name}' in {folder} (shipped: {', '.join(shipped) or 'none'})")
    return path

"""Robot and scene models, addressed as package://rgb2dmp/... through package.xml."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
PACKAGE_XML = MODELS_DIR / "package.xml"

"""Package layout that pyproject.toml cannot express: the deck templates live in ``templates/``
at the repository root (the design's layout) and install as the package data of
``orchestrator.templates``, so that an installed copy renders decks without the checkout."""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["orchestrator", "orchestrator.*", "jkr_kernel",
                                    "jkr_kernel.*"]) + ["orchestrator.templates"],
    package_dir={"orchestrator.templates": "templates"},
)

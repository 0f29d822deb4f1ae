"""The versions helper: the same strings as each package's ``__version__``, ours without
importing the package from its bottom layer."""

from __future__ import annotations

import importlib
import platform

import numpy as np
import pytest

import sb3_wsis
from sb3_wsis.common import versions as versions_module
from sb3_wsis.common.versions import versions


def test_versions_in_the_order_given_with_each_package_s_own_string() -> None:
    got = versions(("sb3_wsis", "python", "numpy"))
    assert list(got) == ["sb3_wsis", "python", "numpy"]
    assert got == {
        "sb3_wsis": sb3_wsis.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def test_our_version_comes_from_version_txt_not_from_importing_the_package(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = importlib.import_module

    def refuse_ours(name: str, *args: object) -> object:
        if name == "sb3_wsis" or name.startswith("sb3_wsis."):
            raise AssertionError(f"versions() imported {name}")
        return real(name, *args)

    monkeypatch.setattr(versions_module.importlib, "import_module", refuse_ours)
    assert versions(("sb3_wsis", "numpy")) == {"sb3_wsis": sb3_wsis.__version__, "numpy": np.__version__}
    assert sb3_wsis.__version__ == versions_module.VERSION_FILE.read_text().strip() != ""

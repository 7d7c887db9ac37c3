# SPDX-License-Identifier: GPL-3.0-or-later
"""The host side of the PIL harness (``firmware/pil/``, ``make pil``): ``inputs`` generates the
harness's fixed inputs as C, ``run`` runs it under QEMU and reports its costs, ``budgets`` loads
``fixtures/budgets/pil/pil.toml``."""

"""Seed Fig. 6.7 / 6.8 closed-loop study: plots and outcomes into results/fig6_8.

Same as ``balance_control study --out results/fig6_8 --subject config/subject.yaml
--config config/balance_controller.yaml``.
"""

from __future__ import annotations

from pathlib import Path

from balance_control.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    cli_main(["study", "--out", str(ROOT / "results" / "fig6_8"),
              "--subject", str(ROOT / "config" / "subject.yaml"),
              "--config", str(ROOT / "config" / "balance_controller.yaml")])


if __name__ == "__main__":
    main()

"""``python -m biped_ocp`` runs the command-line interface."""

from biped_ocp.cli.main import console

if __name__ == "__main__":
    console()

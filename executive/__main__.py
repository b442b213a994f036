"""``python -m executive`` runs the ``ariadne`` command line."""

from executive.cli.main import main

main()

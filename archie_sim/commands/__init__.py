"""One module per `archie-sim` subcommand; see `archie_sim.cli`."""

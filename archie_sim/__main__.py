import sys

from archie_sim.cli import main

sys.exit(main())

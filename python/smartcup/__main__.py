import sys

from smartcup.cli import main

sys.exit(main())

import sys

from mjpath.cli import main

sys.exit(main())

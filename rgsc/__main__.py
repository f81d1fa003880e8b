import sys

from rgsc.cli import main

sys.exit(main())

import sys

from jaxvo.cli import main

sys.exit(main())

import sys

from apfcc2d.apps.cli import main

sys.exit(main())

import sys

from hitl_study.cli import main

sys.exit(main())

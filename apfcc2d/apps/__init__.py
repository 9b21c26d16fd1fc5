"""The applications on top: the command line, compare, paper, report, sweep."""

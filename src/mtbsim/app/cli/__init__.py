"""The command line: the parser, the commands (a thin adapter: parse -> load -> run ->
save) and the progress bars."""

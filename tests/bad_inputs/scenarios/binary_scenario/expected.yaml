# a PNG-like binary file given as a scenario
expect:
  - a UTF-8 text file
  - "not UTF-8 (a binary file?)"

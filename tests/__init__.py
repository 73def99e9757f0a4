"""The test suite, a package so that test modules of one name in different folders (cli/test_map.py,
mapping/test_map.py) import as distinct modules (tests.cli.test_map, tests.mapping.test_map)."""

"""Validates JSON documents (and TOML inputs, read as the same data) against asmplan's checked-in JSON Schemas with the
`jsonschema` package, an implementation independent of the Rust code that wrote
both. Usage: validate.py SCHEMA_DIR NAME=FILE... ; prints one line per failure and
exits 1 if any document does not validate."""
import json
import sys
import tomllib

import jsonschema

schema_dir = sys.argv[1]
failed = 0
for arg in sys.argv[2:]:
    name, path = arg.split("=", 1)
    with open(f"{schema_dir}/{name}.schema.json") as f:
        schema = json.load(f)
    if path.endswith(".toml"):
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    else:
        with open(path) as f:
            doc = json.load(f)
    validator = jsonschema.Draft7Validator(schema)
    errors = list(validator.iter_errors(doc))
    for e in errors[:5]:
        print(f"{path}: {'/'.join(map(str, e.absolute_path))}: {e.message}")
    failed += bool(errors)
print(f"{len(sys.argv) - 2 - failed} of {len(sys.argv) - 2} documents valid")
sys.exit(1 if failed else 0)

#!/usr/bin/env python3
"""Validates 3D Tiles JSON (tileset.json, subtree JSON) against the official 3D Tiles 1.1 JSON
Schemas (draft 2020-12), with python3-jsonschema (Debian's package).

    validate-tileset.py SCHEMA_DIR [--subtree] FILE...

SCHEMA_DIR holds tileset.schema.json and the files it references (../shared/schemas/3d-tiles-1.1).
Prints one JSON report on stdout: [{"file": ..., "errors": [{"path": "/root/children/0", "message": ...}]}].
Exit status: 0 every file is valid, 1 some file is not, 2 the check could not run.
"""
import json
import pathlib
import sys
import warnings


def validator_for(schema_file):
    import jsonschema

    schema = json.loads(schema_file.read_text())
    base = schema_file.resolve().as_uri()
    try:  # jsonschema >= 4.18: a referencing registry over the schema folder
        import referencing
        from referencing.jsonschema import DRAFT202012

        folder = schema_file.resolve().parent

        def retrieve(uri):
            path = pathlib.Path(uri.removeprefix("file://"))
            if not path.is_absolute():
                path = folder / uri
            return referencing.Resource.from_contents(json.loads(path.read_text()), default_specification=DRAFT202012)

        registry = referencing.Registry(retrieve=retrieve)
        schema = dict(schema)
        schema["$id"] = base
        return jsonschema.Draft202012Validator(schema, registry=registry)
    except ImportError:  # Debian 12's jsonschema 4.10: a RefResolver reading file: URIs
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            resolver = jsonschema.RefResolver(base_uri=base, referrer=schema)
            return jsonschema.Draft202012Validator(schema, resolver=resolver)


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    schema_dir = pathlib.Path(argv[1])
    files = argv[2:]
    schema_name = "tileset.schema.json"
    if files and files[0] == "--subtree":
        schema_name, files = "Subtree/subtree.schema.json", files[1:]
    try:
        validator = validator_for(schema_dir / schema_name)
    except Exception as e:  # no jsonschema, no schema folder
        print(json.dumps({"harnessError": f"{type(e).__name__}: {e}"}))
        return 2
    report, bad = [], False
    for f in files:
        try:
            doc = json.loads(pathlib.Path(f).read_text())
            errors = [{"path": "/" + "/".join(str(p) for p in e.absolute_path), "message": e.message[:500]}
                      for e in validator.iter_errors(doc)]
        except Exception as e:
            errors = [{"path": "", "message": f"{type(e).__name__}: {e}"}]
        bad = bad or bool(errors)
        report.append({"file": f, "errors": errors})
    print(json.dumps(report))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

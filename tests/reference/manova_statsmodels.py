#!/usr/bin/env python3
"""Independent one-way MANOVA of a labelled feature CSV with statsmodels.

Usage: python3 tests/reference/manova_statsmodels.py FILE [--group-column NAME]

FILE has a header row, numeric feature columns and one label column (default
the column named label/class, else the last non-numeric one). Prints one JSON
object: for each of wilks_lambda, pillai_trace, hotelling_lawley_trace and
roy_greatest_root its value, num_df, den_df, f_value and p_value, as
statsmodels.multivariate.manova.MANOVA reports them for the group term.

Exit status 3 (with a message naming `pip install statsmodels`) when
statsmodels or pandas cannot be imported.
"""

import argparse
import json
import sys

try:
    import pandas as pd
    from statsmodels.multivariate.manova import MANOVA
except ImportError as err:  # pragma: no cover - environment problem
    print(f"cannot import statsmodels/pandas ({err}); run: pip install statsmodels "
          "(see tests/requirements.txt)", file=sys.stderr)
    sys.exit(3)

ROWS = {
    "wilks_lambda": "Wilks' lambda",
    "pillai_trace": "Pillai's trace",
    "hotelling_lawley_trace": "Hotelling-Lawley trace",
    "roy_greatest_root": "Roy's greatest root",
}
COLUMNS = {
    "value": "Value",
    "num_df": "Num DF",
    "den_df": "Den DF",
    "f_value": "F Value",
    "p_value": "Pr > F",
}


def group_column(frame, requested):
    if requested is not None:
        return requested
    for name in frame.columns:
        if name.lower() in ("label", "class"):
            return name
    numeric = frame.apply(lambda c: pd.to_numeric(c, errors="coerce").notna().all())
    non_numeric = [name for name in frame.columns if not numeric[name]]
    if not non_numeric:
        sys.exit("cannot tell which column is the label")
    return non_numeric[-1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--group-column")
    args = parser.parse_args()

    frame = pd.read_csv(args.file, comment="#", skipinitialspace=True)
    label = group_column(frame, args.group_column)
    features = [c for c in frame.columns if c != label]
    # Neutral names keep the formula independent of the header's spelling.
    renamed = {name: f"y{i}" for i, name in enumerate(features)}
    data = frame.rename(columns=renamed)
    data["group"] = frame[label].astype(str)
    formula = " + ".join(renamed.values()) + " ~ C(group)"
    test = MANOVA.from_formula(formula, data=data).mv_test()
    table = test.results["C(group)"]["stat"]
    out = {
        key: {field: float(table.loc[row, column]) for field, column in COLUMNS.items()}
        for key, row in ROWS.items()
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

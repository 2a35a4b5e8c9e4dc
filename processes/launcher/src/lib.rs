//! hilrig run: starts the plant, one dyno per unit and a logger as OS processes, supervises them, writes summary.json.

//! The plant process: the hard-timed loop that steps the virtual vehicle against the units' feedback.

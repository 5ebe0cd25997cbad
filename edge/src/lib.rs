//! Edge agents (see issue: edge agents). Sources land here.

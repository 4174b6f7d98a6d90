//! `crackdiag`: the crack analyzer (diagnose depth and location from recorded
//! probe signals, and score it). Not built yet: it prints its usage.

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!(
        "crackdiag: diagnose crack depth and location from crackrig MCAP recordings\n\n\
         usage:\n  crackdiag diagnose FILE.mcap [--method paper|fit] [--assume gfc|notch] [--json] [--plot DIR]\n  \
         crackdiag score DIR|FILES... [-o REPORT_DIR] [--jobs N]\n\n\
         not implemented yet: the recording format (crackrig simulate) comes first."
    );
    ExitCode::from(2)
}

//! The `--split` choice shared by the subcommands that read part of a dataset.

use clap::ValueEnum;
use h2oca_data::split::SplitPart;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SplitChoice {
    Train,
    Val,
    Test,
    All,
}

impl SplitChoice {
    pub fn accepts(self, part: SplitPart) -> bool {
        match self {
            SplitChoice::All => true,
            SplitChoice::Train => part == SplitPart::Train,
            SplitChoice::Val => part == SplitPart::Val,
            SplitChoice::Test => part == SplitPart::Test,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SplitChoice::Train => "train",
            SplitChoice::Val => "val",
            SplitChoice::Test => "test",
            SplitChoice::All => "all",
        }
    }
}

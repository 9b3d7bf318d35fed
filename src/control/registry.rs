//! The laws as one list. [`laws!`] below defines the [`Law`] enum, [`Law::ALL`] and
//! [`Law::info`] from one table, and each law's module holds its [`LawInfo`]: name, integer
//! code, description, plot style and the gains it reads. The FMU's enumeration, the C
//! header's constants (checked at compile time against the codes), the C ABI's bad-law
//! message, the CLI's `--law` values and the plots' styles all read it, so adding a law is
//! one line here, its module, and its arm of the dispatch in [`super::Controller`], which the
//! compiler demands.

use serde::{Deserialize, Serialize};

/// How a law's curves are drawn: colour, width and dash pattern (in pixels; `None` solid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotStyle {
    pub rgb: (u8, u8, u8),
    pub width: u32,
    /// `(dash, gap)` lengths of a dashed line.
    pub dash: Option<(u32, u32)>,
}

/// Everything the front ends need to know about a law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawInfo {
    /// Lower-case name: files, JSON keys, the CLI's `--law`, the FMU's enumeration item.
    pub name: &'static str,
    /// Integer code of the FMU's enumeration and the C ABI's `FBRMS_LAW_*`: the position in [`Law::ALL`].
    pub code: i32,
    /// Label in tables and legends.
    pub label: &'static str,
    /// Said after the label in the comparison tables, e.g. that a law is not the paper's.
    pub note: Option<&'static str>,
    /// One line: what the law does (CLI help, FMU item description).
    pub description: &'static str,
    pub style: PlotStyle,
    /// The `GainParams` fields the law reads besides the task gains every law uses
    /// (`kp`, `kd`, `joint_damping`).
    pub gains: &'static [&'static str],
    /// Rough cost of a simulation step relative to NONE's, to schedule parallel runs.
    pub relative_step_cost: f64,
}

impl LawInfo {
    /// The label with its note, as in the comparison tables: `COUPLED (beyond the paper)`.
    pub fn table_label(&self) -> String {
        match self.note {
            Some(note) => format!("{} ({note})", self.label),
            None => self.label.to_string(),
        }
    }
}

macro_rules! laws {
    ($($(#[$doc:meta])* $variant:ident => $module:ident,)*) => {
        /// The null-space law that picks `xi`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "lowercase")]
        pub enum Law {
            $($(#[$doc])* $variant,)*
        }

        impl Law {
            /// Every law, in the order of their codes.
            pub const ALL: [Law; [$(Law::$variant),*].len()] = [$(Law::$variant),*];

            /// The law's entry in the registry.
            pub const fn info(self) -> &'static LawInfo {
                match self {
                    $(Law::$variant => &super::$module::INFO,)*
                }
            }
        }
    };
}

laws! {
    /// Baseline, not in the paper: `xi = 0`; only `D_mc` acts on the self-motion.
    None => none,
    /// Minimum base deflection force/torque: drive `F_ext` to zero (eq 21).
    Mbdf => mbdf,
    /// Base energy dissipation path: drive `F_ext` to `+G qd_b` (eq 29, sign corrected).
    Bedp => bedp,
    /// LQR on the base state: drive `F_ext` to `u* = -W^-1 B^T P x_b` (eqs 35-38).
    Lqr => lqr,
    /// Beyond the paper: LQR on the whole closed loop, self-motion included.
    Coupled => coupled,
}

// Codes are positions in `ALL`, names are distinct: the FMU's enumeration and the C ABI rely on both.
const _: () = {
    let mut i = 0;
    while i < Law::ALL.len() {
        assert!(Law::ALL[i].info().code == i as i32 && Law::ALL[i] as i32 == i as i32);
        let mut j = 0;
        while j < i {
            assert!(!const_str_eq(Law::ALL[i].info().name, Law::ALL[j].info().name));
            j += 1;
        }
        i += 1;
    }
};

const fn const_str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// `(name, description)` per law in code order: the FMU's enumeration items.
pub const ENUMERATION_ITEMS: [(&str, &str); Law::ALL.len()] = {
    let mut items = [("", ""); Law::ALL.len()];
    let mut i = 0;
    while i < items.len() {
        let info = Law::ALL[i].info();
        items[i] = (info.name, info.description);
        i += 1;
    }
    items
};

impl Law {
    /// Lower-case name, as used in files, the CLI and the FMU's enumeration.
    pub const fn name(self) -> &'static str {
        self.info().name
    }

    pub fn from_name(name: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|l| l.name().eq_ignore_ascii_case(name))
    }

    /// The FMU's and the C ABI's integer code (the position in [`Law::ALL`]).
    pub const fn code(self) -> i32 {
        self.info().code
    }

    pub fn from_code(code: i32) -> Option<Law> {
        usize::try_from(code).ok().and_then(|i| Law::ALL.get(i).copied())
    }

    /// `NONE, MBDF, ...`: the laws' labels, for descriptions.
    pub fn labels_text() -> String {
        Law::ALL.iter().map(|l| l.info().label).collect::<Vec<_>>().join(", ")
    }

    /// `none (0), mbdf (1), ...`: the codes in words, for messages and descriptions.
    pub fn codes_text() -> String {
        Law::ALL.iter().map(|l| format!("{} ({})", l.name(), l.code())).collect::<Vec<_>>().join(", ")
    }
}

impl std::fmt::Display for Law {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

//! One entry point for mesh quality improvement: [`Improver`] runs untangling, feasible Newton
//! and the worst-cell pattern search as asked, and [`step_hook`] turns it into the per-step hook
//! of the FEMWARP step control (Algorithm 1, line 23).

use super::newton::{feasible_newton, NewtonOptions, NewtonReport, StoppingRule};
use super::pattern_search::{pattern_search, PatternSearchOptions, PatternSearchReport};
use super::untangle::{untangle, UntangleOptions, UntangleReport};
use super::QualityError;
use crate::geometry::{Dim, Dimension, Mesh};
use crate::{Error, Result};

/// Which improvement to run: the scenario's `[improve] method`, `improve --method` and
/// `warp --improve`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Method {
    /// No improvement.
    None,
    /// Feasible Newton on the mean square inverse mean ratio.
    Newton,
    /// Worst-cell pattern search.
    #[serde(rename = "ps")]
    #[value(name = "ps")]
    PatternSearch,
    /// Untangling only.
    Untangle,
    /// Untangling where needed, then feasible Newton, then the pattern search (where the
    /// worst cell is above [`Improver::ps_threshold`]).
    #[default]
    All,
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        <Method as clap::ValueEnum>::from_str(s, false).map_err(|_| {
            QualityError::UnknownMethod {
                name: s.to_string(),
            }
            .into()
        })
    }
}

/// The improvement after every FEMWARP step: the scenario's `[improve]` section.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImproveOptions {
    /// What to run.
    pub method: Method,
    /// The tolerance of feasible Newton's stopping rule.
    pub tol: f64,
    /// Feasible Newton's stopping rule: the relative change of the objective below `tol`
    /// (default), or Mesquite's successive improvement.
    pub stop: StoppingRule,
    /// With [`Method::All`], the pattern search runs when the worst cell's inverse mean ratio
    /// is above this.
    pub ps_threshold: f64,
}

impl Default for ImproveOptions {
    fn default() -> Self {
        ImproveOptions {
            method: Method::All,
            tol: NewtonOptions::default().tol,
            stop: StoppingRule::default(),
            ps_threshold: 3.0,
        }
    }
}

impl ImproveOptions {
    /// The improver these options describe.
    pub fn improver(&self) -> Improver {
        let mut i = Improver::new(self.method);
        i.newton.tol = self.tol;
        i.newton.stop = self.stop;
        i.ps_threshold = Some(self.ps_threshold);
        i
    }
}

/// What an [`Improver`] did, stage by stage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImproveReport {
    /// The untangling, if it ran.
    pub untangle: Option<UntangleReport>,
    /// Feasible Newton, if it ran.
    pub newton: Option<NewtonReport>,
    /// The pattern search, if it ran.
    pub pattern_search: Option<PatternSearchReport>,
}

/// A configured mesh improvement.
#[derive(Debug, Clone, PartialEq)]
pub struct Improver {
    /// What to run.
    pub method: Method,
    /// Feasible Newton's parameters.
    pub newton: NewtonOptions,
    /// The pattern search's parameters.
    pub pattern_search: PatternSearchOptions,
    /// Untangling's parameters.
    pub untangle: UntangleOptions,
    /// With [`Method::All`], the pattern search runs only where the worst cell's inverse mean
    /// ratio is above this (always when `None`).
    pub ps_threshold: Option<f64>,
}

impl Improver {
    /// An improver with default parameters.
    pub fn new(method: Method) -> Self {
        Improver {
            method,
            newton: NewtonOptions::default(),
            pattern_search: PatternSearchOptions::default(),
            untangle: UntangleOptions::default(),
            ps_threshold: None,
        }
    }

    /// Improves `mesh` in place. `Newton` and `PatternSearch` need a mesh without inverted cells
    /// (the error says to untangle first); `All` untangles when needed.
    pub fn improve<const D: usize>(&self, mesh: &mut Mesh<D>) -> Result<ImproveReport>
    where
        Dim<D>: Dimension<D>,
    {
        let mut r = ImproveReport::default();
        match self.method {
            Method::None => {}
            Method::Newton => r.newton = Some(feasible_newton(mesh, &self.newton)?),
            Method::PatternSearch => {
                r.pattern_search = Some(pattern_search(mesh, &self.pattern_search)?)
            }
            Method::Untangle => r.untangle = Some(untangle(mesh, &self.untangle)?),
            Method::All => {
                r.untangle = Some(untangle(mesh, &self.untangle)?);
                r.newton = Some(feasible_newton(mesh, &self.newton)?);
                let worst = || crate::quality::QualityStats::of(mesh).max;
                if self.ps_threshold.is_none_or(|t| worst() > t) {
                    r.pattern_search = Some(pattern_search(mesh, &self.pattern_search)?);
                }
            }
        }
        Ok(r)
    }
}

/// The per-step hook of the FEMWARP step control: `FnMut(&mut Mesh<D>, &Info) -> Result<()>`
/// for whatever step information `Info` the step control passes (ignored here).
pub fn step_hook<const D: usize, Info>(
    improver: Improver,
) -> impl FnMut(&mut Mesh<D>, &Info) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    move |mesh: &mut Mesh<D>, _info: &Info| improver.improve(mesh).map(|_| ())
}

/// The hook for `--improve newton|all` (or `ps`, `untangle`).
pub fn hook_from_arg<const D: usize, Info>(
    arg: &str,
) -> Result<impl FnMut(&mut Mesh<D>, &Info) -> Result<()>>
where
    Dim<D>: Dimension<D>,
{
    Ok(step_hook(Improver::new(arg.parse()?)))
}

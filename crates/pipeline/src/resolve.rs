//! Phase 2: stage names, option names and types, wiring (named inputs; required
//! inputs otherwise by artifact kind), input files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::context::{ResolvedStage, Stage};
use crate::diag::{Diagnostic, Diagnostics, did_you_mean, did_you_mean_option, list};
use crate::ids::{OutputRef, StageId};
use crate::options::check_option_value;
use crate::parse::{ParsedPipeline, ParsedStage, ProjectConfig};
use crate::registry::Registry;
use crate::spec::{ArtifactKind, OptionDefault, OptionType};
use crate::value::{Span, Val, parse_value_text};

/// One input file named by a stage option; hashed into the manifest at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct InputFile {
    /// As written in the config (relative to the config's folder), for the manifest.
    pub name: String,
    /// Where it is read from.
    pub path: PathBuf,
}

/// A pipeline ready to run: nothing left that can fail because of the config text.
#[derive(Clone, Debug)]
pub struct ResolvedPipeline {
    pub(crate) file: String,
    pub(crate) source: String,
    pub(crate) base_dir: PathBuf,
    pub(crate) out_base: Option<PathBuf>,
    pub(crate) output_span: Option<Span>,
    pub(crate) project: ProjectConfig,
    pub(crate) stages: Vec<ResolvedStage>,
    pub(crate) input_files: Vec<InputFile>,
}

impl ResolvedPipeline {
    pub fn file(&self) -> &str {
        &self.file
    }
    pub fn project(&self) -> &ProjectConfig {
        &self.project
    }
    pub fn stages(&self) -> &[ResolvedStage] {
        &self.stages
    }
    pub fn input_files(&self) -> &[InputFile] {
        &self.input_files
    }
    /// The output folder the config asks for: `[project] output` against the output
    /// base (see [`crate::ParsedPipeline::with_output_base`]; default the config folder).
    pub fn default_out_dir(&self) -> PathBuf {
        self.out_base
            .as_deref()
            .unwrap_or(&self.base_dir)
            .join(&self.project.output)
    }

    /// Where the output folder was named: `file:line:col` of `[project] output`, or
    /// the file name when the folder is the default `out/<name>`.
    pub fn output_origin(&self) -> String {
        match &self.output_span {
            Some(span) => Diagnostic::at(&self.file, &self.source, span.clone(), "").location(),
            None => self.file.clone(),
        }
    }
    pub fn base_dir(&self) -> &Path {
        &self.base_dir
    }
}

fn default_id(name: &str) -> &str {
    name.rsplit('.').next().unwrap_or(name)
}

impl ParsedPipeline {
    /// Check the pipeline against the registry. Every problem is reported, each at
    /// its place in the file; nothing is created or run.
    pub fn resolve(&self, registry: &Registry) -> Result<ResolvedPipeline, Diagnostics> {
        let mut diags = self.pending.clone();
        let at = |span: Span, msg: String| Diagnostic::at(&self.file, &self.source, span, msg);

        // Stage definitions; `None` for unknown names (reported once, then skipped).
        let defs: Vec<Option<Arc<dyn Stage>>> = self
            .stages
            .iter()
            .map(|s| {
                let found = registry.get_arc(&s.run.value).cloned();
                if found.is_none() {
                    diags.push(
                        at(
                            s.run.span.clone(),
                            format!(
                                "unknown stage `{}`{}",
                                s.run.value,
                                did_you_mean(&s.run.value, registry.names())
                            ),
                        )
                        .with_help(format!(
                            "`cpmesh stages` lists the {} registered stages",
                            registry.len()
                        )),
                    );
                }
                found
            })
            .collect();

        let ids = self.assign_ids(&mut diags, &at);
        let index_of: HashMap<&str, usize> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| (id.0.as_str(), i))
            .collect();

        let mut stages = Vec::new();
        let mut input_files: Vec<InputFile> = Vec::new();
        for (i, (ps, def)) in self.stages.iter().zip(&defs).enumerate() {
            let Some(def) = def else { continue };
            let (options, run_options) =
                self.resolve_options(ps, def.as_ref(), &mut diags, &mut input_files, &at);
            let option_locations = def
                .options()
                .iter()
                .filter_map(|o| {
                    let sv = ps.options.get(o.name)?;
                    Some((o.name, at(sv.span.clone(), String::new()).location()))
                })
                .collect();
            let inputs = self.resolve_inputs(
                i,
                ps,
                def.as_ref(),
                &defs,
                &ids,
                registry,
                &index_of,
                &mut diags,
                &at,
            );
            stages.push(ResolvedStage {
                index: i,
                id: ids[i].clone(),
                stage: def.clone(),
                options,
                run_options,
                inputs,
                dir: ps.dir.clone(),
                location: at(ps.run.span.clone(), String::new()).location(),
                option_locations,
            });
        }

        self.check_file_clashes(&stages, &mut diags, &at);

        diags.finish(ResolvedPipeline {
            file: self.file.clone(),
            source: self.source.clone(),
            base_dir: self.base_dir.clone(),
            out_base: self.out_base.clone(),
            output_span: self.output_span.clone(),
            project: self.project.clone(),
            stages,
            input_files,
        })
    }

    /// Files and folders of two stages that would collide in the output folder
    /// (from each stage's [`Stage::files`] and `dir`): found here, not after the
    /// stages ran.
    fn check_file_clashes(
        &self,
        stages: &[ResolvedStage],
        diags: &mut Diagnostics,
        at: &impl Fn(Span, String) -> Diagnostic,
    ) {
        let places: Vec<crate::names::StageFiles<'_>> = stages
            .iter()
            .map(|s| crate::names::StageFiles {
                id: &s.id.0,
                dir: s.dir.as_deref(),
                files: s.stage.files(&s.run_options),
            })
            .collect();
        for (i, message) in crate::names::file_clashes(&places) {
            let ps = &self.stages[stages[i].index];
            let span = ps.dir_span.clone().unwrap_or_else(|| ps.run.span.clone());
            diags.push(at(span, message));
        }
    }

    /// Explicit ids first, then each unnamed stage gets its name's last segment,
    /// suffixed `_2`, `_3`, ... until unique (so adding an explicit id elsewhere never
    /// renames a stage silently).
    fn assign_ids(
        &self,
        diags: &mut Diagnostics,
        at: &impl Fn(Span, String) -> Diagnostic,
    ) -> Vec<StageId> {
        let mut taken: HashMap<String, usize> = HashMap::new();
        for (i, s) in self.stages.iter().enumerate() {
            if let Some(id) = &s.id {
                if let Some(&first) = taken.get(&id.value) {
                    diags.push(at(
                        id.span.clone(),
                        format!(
                            "duplicate stage id `{}` (also used by stage {})",
                            id.value,
                            first + 1
                        ),
                    ));
                } else {
                    taken.insert(id.value.clone(), i);
                }
            }
        }
        self.stages
            .iter()
            .enumerate()
            .map(|(i, s)| match &s.id {
                Some(id) => StageId(id.value.clone()),
                None => {
                    let base = default_id(&s.run.value).to_string();
                    let mut cand = base.clone();
                    let mut n = 2;
                    while taken.contains_key(&cand) {
                        cand = format!("{base}_{n}");
                        n += 1;
                    }
                    taken.insert(cand.clone(), i);
                    StageId(cand)
                }
            })
            .collect()
    }

    fn resolve_options(
        &self,
        ps: &ParsedStage,
        def: &dyn Stage,
        diags: &mut Diagnostics,
        input_files: &mut Vec<InputFile>,
        at: &impl Fn(Span, String) -> Diagnostic,
    ) -> (Vec<(&'static str, toml::Value)>, toml::Table) {
        let specs = def.options();
        let before = diags.len();
        for (k, _) in &ps.options.entries {
            if !specs.iter().any(|o| o.name == k.name) {
                diags.push(
                    at(
                        k.span.clone(),
                        format!(
                            "unknown option `{}` for stage `{}`{}",
                            k.name,
                            def.name(),
                            did_you_mean_option(&k.name, specs.iter().map(|o| o.name))
                        ),
                    )
                    .with_help(format!(
                        "options of `{}`: {}",
                        def.name(),
                        list(specs.iter().map(|o| o.name))
                    )),
                );
            }
        }
        let mut options = Vec::new();
        let mut run_options = toml::Table::new();
        let mut spans: HashMap<&str, Span> = HashMap::new();
        for spec in specs {
            let val = match ps.options.get(spec.name) {
                Some(sv) => match check_option_value(spec, &sv.val, self.project.unit()) {
                    Ok(v) => {
                        spans.insert(spec.name, sv.span.clone());
                        if spec.input_file
                            && let Val::Str(p) = &v
                        {
                            let path = self.base_dir.join(p);
                            if path.is_file() {
                                if !input_files.iter().any(|f| f.path == path) {
                                    input_files.push(InputFile {
                                        name: p.clone(),
                                        path: path.clone(),
                                    });
                                }
                            } else {
                                diags.push(
                                    at(
                                        sv.span.clone(),
                                        format!(
                                            "input file `{p}` for option `{}` not found (looked for {})",
                                            spec.name,
                                            path.display()
                                        ),
                                    )
                                    .with_help("paths are relative to the config file's folder"),
                                );
                            }
                        }
                        Some(v)
                    }
                    Err(e) => {
                        diags.push(at(
                            sv.span.clone(),
                            format!("option `{}` of stage `{}`: {e}", spec.name, def.name()),
                        ));
                        None
                    }
                },
                None => match spec.default {
                    OptionDefault::Value(text) => {
                        match parse_value_text(text)
                            .and_then(|v| check_option_value(spec, &v, self.project.unit()))
                        {
                            Ok(v) => Some(v),
                            // The registry checked every default; keep going rather than panic.
                            Err(e) => {
                                diags.push(at(
                                    ps.run.span.clone(),
                                    format!("bad default for `{}`: {e}", spec.name),
                                ));
                                None
                            }
                        }
                    }
                    OptionDefault::Optional => None,
                    OptionDefault::Required => {
                        diags.push(
                            at(
                                ps.span.clone(),
                                format!(
                                    "missing required option `{}` ({}) for stage `{}`",
                                    spec.name,
                                    spec.ty,
                                    def.name()
                                ),
                            )
                            .with_help(format!(
                                "add `{} = ...` under [stage.options]: {}",
                                spec.name, spec.doc
                            )),
                        );
                        None
                    }
                },
            };
            if let Some(v) = val {
                let tv = v.to_toml();
                let run_v = match (&spec.ty, &tv) {
                    (OptionType::Path, toml::Value::String(p)) => {
                        toml::Value::String(self.base_dir.join(p).to_string_lossy().into_owned())
                    }
                    _ => tv.clone(),
                };
                run_options.insert(spec.name.to_string(), run_v);
                options.push((spec.name, tv));
            }
        }
        // Cross-option checks only make sense when every option has its type.
        if diags.len() == before {
            let table: toml::Table = options
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect();
            for issue in def.validate(&table) {
                let span = issue
                    .option
                    .as_deref()
                    .and_then(|o| spans.get(o).cloned())
                    .unwrap_or_else(|| ps.run.span.clone());
                let msg = match &issue.option {
                    Some(o) => format!("option `{o}` of stage `{}`: {}", def.name(), issue.message),
                    None => format!("stage `{}`: {}", def.name(), issue.message),
                };
                diags.push(at(span, msg));
            }
        }
        (options, run_options)
    }

    #[allow(clippy::too_many_arguments)]
    fn resolve_inputs(
        &self,
        i: usize,
        ps: &ParsedStage,
        def: &dyn Stage,
        defs: &[Option<Arc<dyn Stage>>],
        ids: &[StageId],
        registry: &Registry,
        index_of: &HashMap<&str, usize>,
        diags: &mut Diagnostics,
        at: &impl Fn(Span, String) -> Diagnostic,
    ) -> Vec<(&'static str, Option<OutputRef>)> {
        let slots = def.inputs();
        // Several entries only for list slots (`slot = ["a", "b"]`), in config order.
        let mut wired: HashMap<&'static str, Vec<OutputRef>> = HashMap::new();
        for (key, target) in &ps.inputs {
            let Some(slot) = slots.iter().find(|s| s.name == key.name) else {
                diags.push(
                    at(
                        key.span.clone(),
                        format!(
                            "unknown input `{}` for stage `{}`{}",
                            key.name,
                            def.name(),
                            did_you_mean(&key.name, slots.iter().map(|s| s.name))
                        ),
                    )
                    .with_help(format!(
                        "inputs of `{}`: {}",
                        def.name(),
                        list(slots.iter().map(|s| s.name))
                    )),
                );
                continue;
            };
            if !slot.many && wired.contains_key(slot.name) {
                diags.push(at(
                    target.span.clone(),
                    format!(
                        "input `{}` of stage `{}` takes one output, not a list",
                        slot.name,
                        def.name()
                    ),
                ));
                continue;
            }
            if target.value.is_empty() {
                // An empty value leaves the slot unwired (documented in CONFIG.md).
                if slot.required {
                    diags.push(
                        at(
                            target.span.clone(),
                            format!(
                                "input `{}` of stage `{}` is required and cannot be unset",
                                slot.name,
                                def.name()
                            ),
                        )
                        .with_help(format!(
                            "name a stage that produces {}, or remove the key to wire it by kind",
                            slot.kind
                        )),
                    );
                } else {
                    // Named but empty: unwired (the slot is still listed).
                    wired.entry(slot.name).or_default();
                }
                continue;
            }
            let (tid, tout) = match target.value.split_once('.') {
                Some((a, b)) => (a, Some(b)),
                None => (target.value.as_str(), None),
            };
            let Some(&j) = index_of.get(tid) else {
                diags.push(
                    at(
                        target.span.clone(),
                        format!(
                            "input `{}` is wired to unknown stage id `{tid}`{}",
                            slot.name,
                            did_you_mean(tid, ids[..i].iter().map(|s| s.0.as_str()))
                        ),
                    )
                    .with_help(format!(
                        "earlier stages: {}",
                        list(ids[..i].iter().map(|s| s.0.as_str()))
                    )),
                );
                continue;
            };
            if j >= i {
                diags.push(at(
                    target.span.clone(),
                    format!(
                        "input `{}` is wired to stage `{tid}`, which {}; inputs can only come from earlier stages",
                        slot.name,
                        if j == i { "is this stage" } else { "comes later" }
                    ),
                ));
                continue;
            }
            // Unknown stage at j was reported already; its outputs are unknown.
            let Some(src) = &defs[j] else { continue };
            let outs = src.outputs();
            let chosen = match tout {
                Some(o) => match outs.iter().find(|s| s.name == o) {
                    None => {
                        diags.push(
                            at(
                                target.span.clone(),
                                format!(
                                    "stage `{tid}` (`{}`) has no output `{o}`{}",
                                    src.name(),
                                    did_you_mean(o, outs.iter().map(|s| s.name))
                                ),
                            )
                            .with_help(format!("its outputs: {}", describe_outputs(src.as_ref()))),
                        );
                        continue;
                    }
                    Some(out) if out.kind != slot.kind => {
                        diags.push(at(
                            target.span.clone(),
                            format!(
                                "input `{}` of stage `{}` expects {}, but `{tid}.{o}` is {}",
                                slot.name,
                                def.name(),
                                slot.kind,
                                out.kind
                            ),
                        ));
                        continue;
                    }
                    Some(out) => out,
                },
                None => {
                    let matching: Vec<_> = outs.iter().filter(|s| s.kind == slot.kind).collect();
                    match matching.as_slice() {
                        [one] => *one,
                        [] => {
                            diags.push(
                                at(
                                    target.span.clone(),
                                    format!(
                                        "input `{}` of stage `{}` expects {}, but stage `{tid}` (`{}`) produces no {}",
                                        slot.name,
                                        def.name(),
                                        slot.kind,
                                        src.name(),
                                        slot.kind
                                    ),
                                )
                                .with_help(format!("its outputs: {}", describe_outputs(src.as_ref()))),
                            );
                            continue;
                        }
                        many => {
                            diags.push(at(
                                target.span.clone(),
                                format!(
                                    "stage `{tid}` has several {} outputs ({}); write `{tid}.<output>`",
                                    slot.kind,
                                    list(many.iter().map(|s| s.name))
                                ),
                            ));
                            continue;
                        }
                    }
                }
            };
            wired.entry(slot.name).or_default().push(OutputRef {
                stage: j,
                stage_id: ids[j].clone(),
                output: chosen.name,
            });
        }

        let mut result = Vec::new();
        for slot in slots {
            if let Some(ws) = wired.remove(slot.name) {
                if ws.is_empty() {
                    result.push((slot.name, None));
                }
                result.extend(ws.into_iter().map(|w| (slot.name, Some(w))));
                continue;
            }
            if ps.inputs.iter().any(|(k, _)| k.name == slot.name) {
                // Wired but wrong: already reported.
                result.push((slot.name, None));
                continue;
            }
            // Only a required slot is wired by kind (to the most recent earlier output
            // of its kind); an optional one stays empty unless the config names it, so
            // that no artifact reaches a stage the config did not send it to.
            if !slot.required {
                result.push((slot.name, None));
                continue;
            }
            let found = (0..i).rev().find_map(|j| {
                let src = defs[j].as_ref()?;
                let out = src.outputs().iter().find(|o| o.kind == slot.kind)?;
                Some(OutputRef {
                    stage: j,
                    stage_id: ids[j].clone(),
                    output: out.name,
                })
            });
            if found.is_none() {
                let unknown_before = defs[..i].iter().any(|d| d.is_none());
                if !unknown_before {
                    diags.push(
                        at(
                            ps.span.clone(),
                            format!(
                                "stage `{}` needs input `{}` ({}), but no earlier stage produces {}",
                                def.name(),
                                slot.name,
                                slot.kind,
                                slot.kind
                            ),
                        )
                        .with_help(format!(
                            "add a stage producing {} before it{}",
                            slot.kind,
                            producers_hint(registry, slot.kind)
                        )),
                    );
                }
            }
            result.push((slot.name, found));
        }
        result
    }
}

fn describe_outputs(s: &dyn Stage) -> String {
    let v: Vec<String> = s
        .outputs()
        .iter()
        .map(|o| format!("`{}` ({})", o.name, o.kind))
        .collect();
    if v.is_empty() {
        "(none)".into()
    } else {
        v.join(", ")
    }
}

/// `, e.g. `a`, `b`` naming registered stages that produce `kind`.
fn producers_hint(registry: &Registry, kind: ArtifactKind) -> String {
    let names: Vec<&str> = registry
        .names()
        .filter(|n| {
            registry
                .get(n)
                .is_some_and(|s| s.outputs().iter().any(|o| o.kind == kind))
        })
        .take(4)
        .collect();
    if names.is_empty() {
        String::new()
    } else {
        format!(", e.g. {}", list(names))
    }
}

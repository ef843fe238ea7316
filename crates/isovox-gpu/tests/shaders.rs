//! CPU-only: every WGSL module composes and passes naga's parser and validator (as vello does),
//! so a shader error fails here with a line number, without any GPU; and no branch of any shader
//! depends on uniform-buffer values alone, which lavapipe would specialise at every dispatch.
#![allow(clippy::unwrap_used)]

use isovox_gpu::shader::{MODULES, compose};

#[test]
fn every_shader_parses_and_validates_with_naga() {
    for (name, _) in MODULES {
        let src = compose(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        let mut v = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        );
        v.validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    }
}

#[test]
fn shared_modules_are_included_once() {
    let src = compose("eval").unwrap();
    assert_eq!(src.matches("// ---- module model ----").count(), 1);
    assert_eq!(src.matches("// ---- module spline ----").count(), 1);
    assert!(src.find("module model").unwrap() < src.find("module spline").unwrap());
}

// ---- Branches that lavapipe would specialise per dispatch ----
//
// Mesa's lavapipe "inlines uniforms": every `if` condition and loop terminator that depends only
// on values of a uniform buffer (and constants; a terminator may also use the loop's induction
// variable) makes the shader a candidate for a variant with those values folded in. At every
// dispatch it then clones the shader, folds the values, optimises, hashes and fetches the
// compiled variant from its shader cache, and where that cache is cold or disabled it compiles
// it anew, at every dispatch (docs/design.md). What a branch decides per scene is an override
// constant here (a pipeline variant built once); what it decides per frame mixes in a
// per-invocation value.

/// Where a value comes from: bits of [`UNIFORM`], [`LOCAL`], [`VARYING`]; 0 = constants only.
type Source = u8;
const UNIFORM: Source = 1;
/// A function-local variable: a loop's induction variable counts as uniform in a terminator.
const LOCAL: Source = 2;
/// Anything per invocation: builtins, storage and texture reads, calls (not followed).
const VARYING: Source = 4;

type Locals = std::collections::HashSet<naga::Handle<naga::LocalVariable>>;

/// One function as the analysis sees it: its arguments' sources (joined over its call sites) and
/// its local variables that are ever given a per-invocation value.
struct Scope<'a> {
    module: &'a naga::Module,
    f: &'a naga::Function,
    args: &'a [Source],
    varying: Locals,
}

impl Scope<'_> {
    fn source(&self, e: naga::Handle<naga::Expression>) -> Source {
        use naga::Expression as E;
        let s = |x| self.source(x);
        match &self.f.expressions[e] {
            E::Literal(_) | E::Constant(_) | E::Override(_) | E::ZeroValue(_) => 0,
            E::ArrayLength(_) => 0,
            E::FunctionArgument(i) => self.args.get(*i as usize).copied().unwrap_or(VARYING),
            E::GlobalVariable(g) => match self.module.global_variables[*g].space {
                naga::AddressSpace::Uniform => UNIFORM,
                naga::AddressSpace::Handle => 0,
                _ => VARYING,
            },
            E::LocalVariable(h) if self.varying.contains(h) => VARYING,
            E::LocalVariable(_) => LOCAL,
            E::Load { pointer } => s(*pointer),
            E::Access { base, index } => s(*base) | s(*index),
            E::AccessIndex { base, .. } => s(*base),
            E::Compose { components, .. } => components.iter().fold(0, |a, &c| a | s(c)),
            E::Splat { value, .. } => s(*value),
            E::Swizzle { vector, .. } => s(*vector),
            E::Unary { expr, .. } | E::As { expr, .. } => s(*expr),
            E::Binary { left, right, .. } => s(*left) | s(*right),
            E::Select {
                condition,
                accept,
                reject,
            } => s(*condition) | s(*accept) | s(*reject),
            E::Relational { argument, .. } => s(*argument),
            E::Math {
                arg,
                arg1,
                arg2,
                arg3,
                ..
            } => [Some(*arg), *arg1, *arg2, *arg3]
                .into_iter()
                .flatten()
                .fold(0, |a, x| a | s(x)),
            _ => VARYING,
        }
    }

    /// Marks the local variables that are ever given a per-invocation value (their initialiser
    /// or a store), to a fixed point: an induction variable that starts at one is no uniform
    /// loop bound.
    fn find_varying_locals(&mut self) {
        fn stores(b: &naga::Block, out: &mut Vec<[naga::Handle<naga::Expression>; 2]>) {
            use naga::Statement as S;
            for st in b.iter() {
                match st {
                    S::Store { pointer, value } => out.push([*pointer, *value]),
                    S::Block(b) => stores(b, out),
                    S::If { accept, reject, .. } => {
                        stores(accept, out);
                        stores(reject, out);
                    }
                    S::Switch { cases, .. } => cases.iter().for_each(|c| stores(&c.body, out)),
                    S::Loop {
                        body, continuing, ..
                    } => {
                        stores(body, out);
                        stores(continuing, out);
                    }
                    _ => {}
                }
            }
        }
        let mut stored = Vec::new();
        stores(&self.f.body, &mut stored);
        loop {
            let inits = (self.f.local_variables.iter()).filter_map(|(h, v)| Some((h, v.init?)));
            let stores =
                stored
                    .iter()
                    .filter_map(|&[pointer, value]| match self.f.expressions[pointer] {
                        naga::Expression::LocalVariable(h) => Some((h, value)),
                        _ => None,
                    });
            let new: Vec<_> = inits
                .chain(stores)
                .filter(|&(h, v)| !self.varying.contains(&h) && self.source(v) & VARYING != 0)
                .map(|(h, _)| h)
                .collect();
            if new.is_empty() {
                return;
            }
            self.varying.extend(new);
        }
    }

    /// Walks `block`: joins call-site argument sources into `calls`, and records the conditions
    /// that lavapipe could fold (span, what) into `found`.
    fn walk(
        &self,
        block: &naga::Block,
        in_loop_body: bool,
        calls: &mut Vec<(naga::Handle<naga::Function>, Vec<Source>)>,
        found: &mut Vec<(naga::Span, &'static str)>,
    ) {
        use naga::Statement as S;
        let foldable = |cond, terminator: bool| {
            let src = self.source(cond);
            src & UNIFORM != 0 && src & VARYING == 0 && (src & LOCAL == 0 || terminator)
        };
        let span = |e| self.f.expressions.get_span(e);
        let breaks = |b: &naga::Block| matches!(b.iter().next(), Some(S::Break));
        for st in block.iter() {
            match st {
                S::If {
                    condition,
                    accept,
                    reject,
                } => {
                    let terminator = in_loop_body && (breaks(accept) || breaks(reject));
                    if foldable(*condition, terminator) {
                        found.push((span(*condition), "if"));
                    }
                    self.walk(accept, false, calls, found);
                    self.walk(reject, false, calls, found);
                }
                S::Switch { selector, cases } => {
                    if foldable(*selector, false) {
                        found.push((span(*selector), "switch"));
                    }
                    for c in cases {
                        self.walk(&c.body, false, calls, found);
                    }
                }
                S::Loop {
                    body,
                    continuing,
                    break_if,
                } => {
                    if let Some(b) = break_if
                        && foldable(*b, true)
                    {
                        found.push((span(*b), "break if"));
                    }
                    self.walk(body, true, calls, found);
                    self.walk(continuing, false, calls, found);
                }
                S::Block(b) => self.walk(b, in_loop_body, calls, found),
                // A local passed to a function is taken as per invocation (mostly a loop's
                // running value).
                S::Call {
                    function,
                    arguments,
                    ..
                } => calls.push((
                    *function,
                    arguments
                        .iter()
                        .map(|&a| self.source(a))
                        .map(|s| if s & LOCAL != 0 { s | VARYING } else { s })
                        .collect(),
                )),
                _ => {}
            }
        }
    }
}

/// The conditions lavapipe could fold per dispatch in one composed module: (line, what, function).
fn foldable_conditions(src: &str, module: &naga::Module) -> Vec<(u32, &'static str, String)> {
    let functions: Vec<(Option<naga::Handle<naga::Function>>, &naga::Function)> = module
        .entry_points
        .iter()
        .map(|ep| (None, &ep.function))
        .chain(module.functions.iter().map(|(h, f)| (Some(h), f)))
        .collect();
    // Per function, the sources of its arguments, joined over its call sites; walked again
    // until they stop growing.
    let mut args: std::collections::HashMap<_, Vec<Source>> = Default::default();
    loop {
        let mut changed = false;
        let mut found = Vec::new();
        for &(h, f) in &functions {
            // A function no entry point of this module calls is analysed in the modules that
            // call it (a stage's module composed alone has no kernel).
            if h.is_some_and(|h| !args.contains_key(&h)) {
                continue;
            }
            let own = match h {
                None => vec![VARYING; f.arguments.len()],
                Some(h) => args.get(&h).cloned().unwrap_or(vec![0; f.arguments.len()]),
            };
            let mut scope = Scope {
                module,
                f,
                args: &own,
                varying: Locals::default(),
            };
            scope.find_varying_locals();
            let (mut calls, mut here) = (Vec::new(), Vec::new());
            scope.walk(&f.body, false, &mut calls, &mut here);
            let name = f.name.clone().unwrap_or_default();
            found.extend(
                (here.into_iter())
                    .map(|(span, what)| (span.location(src).line_number, what, name.clone())),
            );
            for (callee, srcs) in calls {
                let entry = args.entry(callee).or_insert_with(|| {
                    changed = true;
                    vec![0; srcs.len()]
                });
                for (a, s) in entry.iter_mut().zip(srcs) {
                    changed |= *a | s != *a;
                    *a |= s;
                }
            }
        }
        if !changed {
            return found;
        }
    }
}

#[test]
fn no_branch_depends_on_uniform_values_alone() {
    let mut report = Vec::new();
    for (name, _) in MODULES {
        let src = compose(name).unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        for (line, what, function) in foldable_conditions(&src, &module) {
            let text = src.lines().nth(line as usize - 1).unwrap_or("").trim();
            report.push(format!(
                "{name}: `{what}` in {function}, composed line {line}: {text}"
            ));
        }
    }
    assert!(
        report.is_empty(),
        "conditions that depend on uniform-buffer values alone (lavapipe builds a variant per \
         dispatch for them: make them override constants or mix in a per-invocation value):\n{}",
        report.join("\n")
    );
}

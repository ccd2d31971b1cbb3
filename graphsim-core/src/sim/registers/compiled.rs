//! A register program compiled to machine code at run time with Cranelift: what a model
//! file runs instead of the register interpreter, with the same arithmetic in the same
//! order (so the same bits) and no dispatch per operation.
//!
//! Each function of the compiled code takes the address of the program's register file.
//! Within one function every register's value lives in an SSA value once loaded or
//! computed, so an operation costs its arithmetic alone; the registers it wrote are
//! stored back once at the function's end. A long program is cut into functions of
//! [`STEPS_PER_FUNCTION`] operations, so that no one function's register allocation
//! grows with the model (every tape of the 1000-stage ladder compiles in 120–135 ms);
//! the cut costs a store and a load of the values that cross it.
//!
//! The elementary functions the tapes call (`sin`, `powf`, …) are Rust's own, called
//! through `extern "C"` shims, so their results are the interpreter's to the bit.

// The one place graphsim runs code it made: calling the compiled functions is unsafe
// because Rust cannot see what they do. What they do is fixed here: read and write the
// register file whose length they were compiled for, and call the shims below.
#![allow(unsafe_code)]

use super::{RegisterTape, Step};
use crate::equations::{Function, powi};
use cranelift_codegen::ir::{
    AbiParam, FuncRef, InstBuilder, MemFlagsData, Signature, Type, Value,
    types::{F64, I32, I64},
};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module, default_libcall_names};
use std::collections::HashMap;
use std::sync::Mutex;

/// Operations per compiled function (see the module's notes).
const STEPS_PER_FUNCTION: usize = 2000;

/// One compiled function over a register file: unsafe to call, since it writes wherever
/// the register indices it was compiled with point from its argument.
type Part = unsafe extern "C" fn(*mut f64);

/// Why a program was not compiled (the interpreter runs it instead).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the tape could not be compiled to machine code: {0}")]
pub struct CompileError(String);

fn failed(what: impl std::fmt::Display) -> CompileError {
    CompileError(what.to_string())
}

/// A register program as machine code.
pub(crate) struct CompiledTape {
    parts: Vec<Part>,
    /// The length of the register file the code was compiled for.
    registers: usize,
    /// Owns the code's memory, freed when the program is dropped. Behind a mutex only
    /// because the module is `Send` but not `Sync`, and the code is shared by threads
    /// (a sweep's runs); nothing locks it but the drop.
    module: Mutex<Option<JITModule>>,
}

impl std::fmt::Debug for CompiledTape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CompiledTape")
            .field("functions", &self.parts.len())
            .field("registers", &self.registers)
            .finish_non_exhaustive()
    }
}

impl Drop for CompiledTape {
    fn drop(&mut self) {
        let module = self
            .module
            .get_mut()
            .map(Option::take)
            .unwrap_or_else(|poisoned| poisoned.into_inner().take());
        if let Some(module) = module {
            // SAFETY: the function pointers into this memory are in `self.parts`, which
            // goes with `self`; no call can be running, since a call borrows `self`.
            unsafe { module.free_memory() };
        }
    }
}

impl CompiledTape {
    /// Compiles the steps run at every call (not the parameters' own, which run once per
    /// parameter set through the interpreter) for a register file of `registers` values.
    pub(crate) fn new(tape: &RegisterTape, registers: usize) -> Result<CompiledTape, CompileError> {
        // Register offsets are 32-bit byte displacements.
        if registers > i32::MAX as usize / 8 {
            return Err(failed("more registers than 32-bit offsets reach"));
        }
        let mut module = host_module()?;
        let shims = Shims::declare(&mut module)?;
        let pointer = module.target_config().pointer_type();
        let mut context = module.make_context();
        let mut builder_context = FunctionBuilderContext::new();
        let mut ids = Vec::new();
        for (index, steps) in tape.steps.chunks(STEPS_PER_FUNCTION).enumerate() {
            context.func.signature.params.push(AbiParam::new(pointer));
            let mut builder = FunctionBuilder::new(&mut context.func, &mut builder_context);
            let shims = shims.in_function(&mut module, builder.func);
            emit_part(&mut builder, steps, &tape.operands, &shims);
            builder.finalize(module.target_config());
            let id = module
                .declare_function(
                    &format!("part{index}"),
                    Linkage::Local,
                    &context.func.signature,
                )
                .map_err(failed)?;
            module.define_function(id, &mut context).map_err(failed)?;
            module.clear_context(&mut context);
            ids.push(id);
        }
        module.finalize_definitions().map_err(failed)?;
        let parts = ids
            .into_iter()
            .map(|id| {
                let code = module.get_finalized_function(id);
                // SAFETY: `code` is the finalized machine code of a function declared
                // with one pointer parameter and no result, in the host's default (C)
                // calling convention, which is what `Part` is; it lives as long as
                // `module`, which the `CompiledTape` owns beside it.
                unsafe { std::mem::transmute::<*const u8, Part>(code) }
            })
            .collect();
        Ok(CompiledTape {
            parts,
            registers,
            module: Mutex::new(Some(module)),
        })
    }

    /// Runs the compiled steps over `registers`, which must be the register file the
    /// program was compiled for (checked: a file of another length is refused).
    pub(crate) fn evaluate(&self, registers: &mut [f64]) -> Result<(), WrongRegisterFile> {
        if registers.len() != self.registers {
            return Err(WrongRegisterFile);
        }
        for part in &self.parts {
            // SAFETY: the code reads and writes registers below `self.registers` alone
            // (every index comes from the tape these registers were laid out for), and
            // the file has exactly that length.
            unsafe { part(registers.as_mut_ptr()) };
        }
        Ok(())
    }
}

/// A register file of another length than the compiled code's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct WrongRegisterFile;

/// A JIT module for this machine's processor, optimizing for speed.
fn host_module() -> Result<JITModule, CompileError> {
    let mut flags = settings::builder();
    // Far calls and absolute addresses: the shims may be anywhere in the process.
    // Cranelift's IR verifier checks the code the tests make; release builds skip its cost.
    let verify = if cfg!(debug_assertions) {
        "true"
    } else {
        "false"
    };
    for (name, value) in [
        ("use_colocated_libcalls", "false"),
        ("is_pic", "false"),
        ("opt_level", "speed"),
        ("enable_verifier", verify),
    ] {
        flags.set(name, value).map_err(failed)?;
    }
    let isa = cranelift_native::builder()
        .map_err(failed)?
        .finish(settings::Flags::new(flags))
        .map_err(failed)?;
    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    for (name, address) in shims() {
        builder.symbol(name, address);
    }
    Ok(JITModule::new(builder))
}

extern "C" fn unary(function: u32, x: f64) -> f64 {
    // The index is `Function as u32` of a listed function (see `call`).
    FUNCTIONS
        .get(function as usize)
        .map_or(f64::NAN, |f| f.apply(x))
}

extern "C" fn power_whole(x: f64, n: i64) -> f64 {
    powi(x, n)
}

extern "C" fn power(x: f64, exponent: f64) -> f64 {
    x.powf(exponent)
}

/// The functions `unary` applies, in their declaration order, so that `Function as u32`
/// indexes them (a test checks it).
pub(super) const FUNCTIONS: [Function; 9] = [
    Function::Sin,
    Function::Cos,
    Function::Tan,
    Function::Sec,
    Function::Exp,
    Function::Log,
    Function::Sqrt,
    Function::Abs,
    Function::Sign,
];

const NAMES: [&str; 3] = ["graphsim_unary", "graphsim_powi", "graphsim_powf"];

fn shims() -> [(&'static str, *const u8); 3] {
    let addresses = [
        unary as *const u8,
        power_whole as *const u8,
        power as *const u8,
    ];
    [0, 1, 2].map(|i| (NAMES[i], addresses[i]))
}

/// The shims as the module knows them.
struct Shims {
    unary: FuncId,
    power_whole: FuncId,
    power: FuncId,
}

/// The shims as one function being built calls them.
struct ShimRefs {
    unary: FuncRef,
    power_whole: FuncRef,
    power: FuncRef,
}

impl Shims {
    fn declare(module: &mut JITModule) -> Result<Shims, CompileError> {
        let call_conv = module.target_config().default_call_conv;
        let mut declare = |name: &str, params: [Type; 2]| {
            let mut signature = Signature::new(call_conv);
            signature.params.extend(params.map(AbiParam::new));
            signature.returns.push(AbiParam::new(F64));
            module
                .declare_function(name, Linkage::Import, &signature)
                .map_err(failed)
        };
        Ok(Shims {
            unary: declare(NAMES[0], [I32, F64])?,
            power_whole: declare(NAMES[1], [F64, I64])?,
            power: declare(NAMES[2], [F64, F64])?,
        })
    }

    fn in_function(
        &self,
        module: &mut JITModule,
        function: &mut cranelift_codegen::ir::Function,
    ) -> ShimRefs {
        ShimRefs {
            unary: module.declare_func_in_func(self.unary, function),
            power_whole: module.declare_func_in_func(self.power_whole, function),
            power: module.declare_func_in_func(self.power, function),
        }
    }
}

/// The values of one function being built: each register's current value, loaded at its
/// first read, with whether the function wrote it; and the registers written, in order.
struct Values<'b, 'f> {
    builder: &'b mut FunctionBuilder<'f>,
    file: Value,
    current: HashMap<u32, (Value, bool)>,
    written: Vec<u32>,
}

impl Values<'_, '_> {
    fn read(&mut self, register: u32) -> Value {
        if let Some(&(value, _)) = self.current.get(&register) {
            return value;
        }
        let value =
            self.builder
                .ins()
                .load(F64, MemFlagsData::trusted(), self.file, offset(register));
        self.current.insert(register, (value, false));
        value
    }

    fn write(&mut self, register: u32, value: Value) {
        let before = self.current.insert(register, (value, true));
        if !before.is_some_and(|(_, written)| written) {
            self.written.push(register);
        }
    }

    fn call(&mut self, function: FuncRef, arguments: &[Value]) -> Value {
        let call = self.builder.ins().call(function, arguments);
        self.builder.inst_results(call)[0]
    }

    /// `operands` folded with `op` in order, from the first (`empty` for none).
    fn fold(
        &mut self,
        operands: &[u32],
        empty: f64,
        op: fn(&mut FunctionBuilder<'_>, Value, Value) -> Value,
    ) -> Value {
        let Some((&first, rest)) = operands.split_first() else {
            return self.builder.ins().f64const(empty);
        };
        let mut total = self.read(first);
        for &operand in rest {
            let value = self.read(operand);
            total = op(self.builder, total, value);
        }
        total
    }
}

fn offset(register: u32) -> i32 {
    // Below i32::MAX / 8 (checked in `CompiledTape::new`).
    (register as usize * 8) as i32
}

fn add(builder: &mut FunctionBuilder<'_>, a: Value, b: Value) -> Value {
    builder.ins().fadd(a, b)
}

fn multiply(builder: &mut FunctionBuilder<'_>, a: Value, b: Value) -> Value {
    builder.ins().fmul(a, b)
}

/// One function: `steps` in order, then the registers they wrote stored back.
fn emit_part(
    builder: &mut FunctionBuilder<'_>,
    steps: &[Step],
    operands: &[u32],
    shims: &ShimRefs,
) {
    let block = builder.create_block();
    builder.append_block_params_for_function_params(block);
    builder.switch_to_block(block);
    builder.seal_block(block);
    let file = builder.block_params(block)[0];
    let mut values = Values {
        builder,
        file,
        current: HashMap::new(),
        written: Vec::new(),
    };
    let span = |start: u32, len: u32| &operands[start as usize..(start + len) as usize];
    for step in steps {
        let (target, value) = match *step {
            Step::Add2 { target, a, b } => (target, values.fold(&[a, b], -0.0, add)),
            Step::Mul2 { target, a, b } => (target, values.fold(&[a, b], 1.0, multiply)),
            // The interpreter's `Iterator::sum` starts from −0.0 and `product` from 1.0,
            // which leave the first operand as it is: a fold from it gives the same bits.
            Step::Sum { target, start, len } => (target, values.fold(span(start, len), -0.0, add)),
            Step::Product { target, start, len } => {
                (target, values.fold(span(start, len), 1.0, multiply))
            }
            Step::Powi { target, base, n } => {
                let base = values.read(base);
                let n = values.builder.ins().iconst(I64, n);
                (target, values.call(shims.power_whole, &[base, n]))
            }
            Step::Powf {
                target,
                base,
                exponent,
            } => {
                let arguments = [values.read(base), values.read(exponent)];
                (target, values.call(shims.power, &arguments))
            }
            Step::Call {
                target,
                function,
                argument,
            } => {
                let x = values.read(argument);
                (target, call(&mut values, shims, function, x))
            }
            Step::Copy { target, source } => (target, values.read(source)),
        };
        values.write(target, value);
    }
    let Values {
        builder,
        current,
        written,
        ..
    } = values;
    for register in written {
        let value = current[&register].0;
        builder
            .ins()
            .store(MemFlagsData::trusted(), value, file, offset(register));
    }
    builder.ins().return_(&[]);
}

/// `function` of `x`: the two that IEEE 754 rounds exactly, as the processor's own
/// instructions; the rest through Rust's implementation.
fn call(values: &mut Values<'_, '_>, shims: &ShimRefs, function: Function, x: Value) -> Value {
    match function {
        Function::Abs => values.builder.ins().fabs(x),
        Function::Sqrt => values.builder.ins().sqrt(x),
        _ => {
            let index = values.builder.ins().iconst(I32, function as i64);
            values.call(shims.unary, &[index, x])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::FUNCTIONS;

    use crate::equations::Function;

    #[test]
    fn a_functions_index_is_its_declaration_order() {
        for (index, function) in FUNCTIONS.into_iter().enumerate() {
            assert_eq!(function as usize, index, "{}", function.name());
        }
        // A function added to the enum stops this match compiling until it is listed.
        let listed = |function: Function| match function {
            Function::Sin
            | Function::Cos
            | Function::Tan
            | Function::Sec
            | Function::Exp
            | Function::Log
            | Function::Sqrt
            | Function::Abs
            | Function::Sign => FUNCTIONS.contains(&function),
        };
        assert!(FUNCTIONS.into_iter().all(listed));
    }
}
